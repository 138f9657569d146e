#include "biscale/charts/ink_image.hpp"

#include <tiffio.h>

#include <cstdarg>
#include <cstdio>
#include <memory>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"

namespace fs = std::filesystem;

namespace biscale::charts {
namespace {

// libtiff reports through callbacks; collect the first message per file
// instead of letting it print to stderr.
int collect_message(TIFF*, void* user, const char* module, const char* fmt, va_list args) {
  auto* message = static_cast<std::string*>(user);
  if (message->empty()) {
    char buf[512];
    std::vsnprintf(buf, sizeof buf, fmt, args);
    *message = std::string(module ? module : "") + (module ? ": " : "") + buf;
  }
  return 1;
}
int ignore_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

struct TiffCloser {
  void operator()(TIFF* t) const { TIFFClose(t); }
};
using TiffPtr = std::unique_ptr<TIFF, TiffCloser>;

TiffPtr open_tiff(const fs::path& path, const char* mode, std::string* message) {
  TIFFOpenOptions* opts = TIFFOpenOptionsAlloc();
  TIFFOpenOptionsSetErrorHandlerExtR(opts, collect_message, message);
  TIFFOpenOptionsSetWarningHandlerExtR(opts, ignore_warning, nullptr);
  TiffPtr tif(TIFFOpenExt(path.c_str(), mode, opts));
  TIFFOpenOptionsFree(opts);
  return tif;
}

}  // namespace

void write_ink_tiff(const fs::path& path, const InkImage& image) {
  const auto& c = image.coverage;
  if (c.channels != int(image.channels.size()) || c.channels < 1 || c.width < 1 || c.height < 1 ||
      c.data.size() != std::size_t(c.width) * c.height * c.channels)
    throw Error(path.string() + ": internal error: ink image and its channel names disagree");
  if (!(image.dpi > 0.0)) throw Error(path.string() + ": the ink image needs a positive resolution (dpi)");
  std::string names;
  for (const auto& n : image.channels) names += n + '\0';
  write_file_atomically(path, [&](const fs::path& tmp) {
    std::string message;
    TiffPtr tif = open_tiff(tmp, "w", &message);
    if (!tif) throw Error(path.string() + ": cannot create TIFF file: " + message);
    TIFF* t = tif.get();
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, std::uint32_t(c.width));
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, std::uint32_t(c.height));
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, c.channels);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_SEPARATED);
    TIFFSetField(t, TIFFTAG_INKSET, INKSET_MULTIINK);
    TIFFSetField(t, TIFFTAG_NUMBEROFINKS, c.channels);
    TIFFSetField(t, TIFFTAG_INKNAMES, int(names.size()), names.c_str());
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_ADOBE_DEFLATE);
    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, std::uint32_t(16));
    TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_INCH);
    TIFFSetField(t, TIFFTAG_XRESOLUTION, float(image.dpi));
    TIFFSetField(t, TIFFTAG_YRESOLUTION, float(image.dpi));
    TIFFSetField(t, TIFFTAG_SOFTWARE, "biscale " BISCALE_VERSION);
    for (int y = 0; y < c.height; ++y)
      if (TIFFWriteScanline(t, const_cast<std::uint8_t*>(&c.at(0, y)), std::uint32_t(y), 0) < 0)
        throw Error(path.string() + ": TIFF write failed: " + message);
    if (!TIFFWriteDirectory(t)) throw Error(path.string() + ": TIFF write failed: " + message);
  });
}

InkImage read_ink_tiff(const fs::path& path) {
  const std::string where = path.string();
  if (!fs::exists(path)) throw Error(where + ": file not found");
  std::string message;
  TiffPtr tif = open_tiff(path, "r", &message);
  if (!tif) throw Error(where + ": not a readable TIFF file (" + message + ")");
  TIFF* t = tif.get();
  std::uint32_t w = 0, h = 0;
  std::uint16_t bits = 0, spp = 0, photometric = 0, planar = PLANARCONFIG_CONTIG, unit = RESUNIT_NONE;
  TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &w);
  TIFFGetField(t, TIFFTAG_IMAGELENGTH, &h);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bits);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetField(t, TIFFTAG_PHOTOMETRIC, &photometric);
  TIFFGetFieldDefaulted(t, TIFFTAG_PLANARCONFIG, &planar);
  if (bits != 8) throw Error(where + ": ink images must have 8 bits per channel, this one has " + std::to_string(bits));
  if (photometric != PHOTOMETRIC_SEPARATED)
    throw Error(where + ": not an ink-coverage image (photometric interpretation " + std::to_string(photometric) +
                ", expected separated)");
  if (planar != PLANARCONFIG_CONTIG) throw Error(where + ": planar TIFF layouts are not supported");
  char* names = nullptr;
  if (!TIFFGetField(t, TIFFTAG_INKNAMES, &names) || !names) throw Error(where + ": the TIFF has no ink names");
  // libtiff keeps the names as given, however many; it counts them here.
  std::uint16_t named = 0;
  if (!TIFFGetField(t, TIFFTAG_NUMBEROFINKS, &named) || named != spp)
    throw Error(where + ": the TIFF names " + std::to_string(named) + " inks for its " + std::to_string(spp) +
                " channels");
  InkImage image;
  for (int k = 0; k < spp; ++k) {
    image.channels.emplace_back(names);
    names += image.channels.back().size() + 1;
  }
  float xres = 0.0f, yres = 0.0f;
  if (!TIFFGetField(t, TIFFTAG_XRESOLUTION, &xres) || !TIFFGetField(t, TIFFTAG_YRESOLUTION, &yres) || xres <= 0.0f)
    throw Error(where + ": the TIFF has no resolution tags");
  TIFFGetFieldDefaulted(t, TIFFTAG_RESOLUTIONUNIT, &unit);
  if (xres != yres) throw Error(where + ": horizontal and vertical resolutions differ");
  image.dpi = unit == RESUNIT_CENTIMETER ? double(xres) * 2.54 : double(xres);
  if (std::size_t(w) * h * spp > (std::size_t(1) << 32)) throw Error(where + ": image too large");
  image.coverage = Image<std::uint8_t>(int(w), int(h), spp);
  for (std::uint32_t y = 0; y < h; ++y)
    if (TIFFReadScanline(t, &image.coverage.at(0, int(y)), y, 0) < 0)
      throw Error(where + ": TIFF read failed at row " + std::to_string(y) + " (" + message + ")");
  return image;
}

void require_channels(const InkImage& image, const std::vector<std::string>& channels, const std::string& where) {
  if (image.channels == channels) return;
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& c : v) s += (s.empty() ? "" : ",") + c;
    return s;
  };
  throw Error(where + ": the image's inks are " + join(image.channels) + ", expected " + join(channels));
}

InkImage shift_ink_image(const InkImage& image, int dx, int dy) {
  InkImage out = image;
  const auto& src = image.coverage;
  auto& dst = out.coverage;
  std::fill(dst.data.begin(), dst.data.end(), std::uint8_t(0));
  for (int y = 0; y < src.height; ++y) {
    const int ty = y + dy;
    if (ty < 0 || ty >= src.height) continue;
    for (int x = 0; x < src.width; ++x) {
      const int tx = x + dx;
      if (tx < 0 || tx >= src.width) continue;
      for (int c = 0; c < src.channels; ++c) dst.at(tx, ty, c) = src.at(x, y, c);
    }
  }
  return out;
}

}  // namespace biscale::charts
