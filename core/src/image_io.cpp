#include "biscale/core/image_io.hpp"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"

namespace fs = std::filesystem;

namespace biscale {
namespace {

template <typename T>
constexpr Imf::PixelType pixel_type() {
  if constexpr (std::is_same_v<T, float>)
    return Imf::FLOAT;
  else
    return Imf::UINT;
}

template <typename T>
void write_exr_impl(const fs::path& path, const Image<T>& image, const std::vector<std::string>& names,
                    const ExrAttributes& attributes, ExrCompression compression) {
  if (int(names.size()) != image.channels || image.width <= 0 || image.height <= 0)
    throw Error(path.string() + ": internal error: image and channel names do not agree");
  write_file_atomically(path, [&](const fs::path& tmp) {
    try {
      Imf::Header header(image.width, image.height);
      header.compression() = compression == ExrCompression::zip ? Imf::ZIP_COMPRESSION : Imf::NO_COMPRESSION;
      for (const auto& name : names) header.channels().insert(name, Imf::Channel(pixel_type<T>()));
      for (const auto& [key, value] : attributes) header.insert(key, Imf::StringAttribute(value));
      Imf::FrameBuffer fb;
      const std::size_t xs = sizeof(T) * image.channels;
      for (int c = 0; c < image.channels; ++c) {
        char* base = reinterpret_cast<char*>(const_cast<T*>(image.data.data()) + c);
        fb.insert(names[c], Imf::Slice(pixel_type<T>(), base, xs, xs * image.width));
      }
      Imf::OutputFile file(tmp.c_str(), header);
      file.setFrameBuffer(fb);
      file.writePixels(image.height);
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      throw Error(path.string() + ": cannot write OpenEXR file: " + e.what());
    }
  });
}

// The most an image's pixels may take, read as 32-bit values: zlib's
// deflate, the strongest of OpenEXR's codecs on constant data, packs at most
// about 1032 bytes into one, and half channels double on reading, so a
// header that claims more than this for its file's real size is damaged,
// whatever its compression.
std::uint64_t pixel_bytes_bound(std::uint64_t file_size) { return 4096 * file_size + (std::uint64_t(1) << 20); }

// An image named where a folder (or nothing) is: said so, before anything
// asks the file system for its size.
void require_regular_file(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path.string() + ": file not found");
  if (!fs::is_regular_file(path, ec)) throw Error(path.string() + ": not a file (a folder or a device?)");
}

// The value sizes of OpenEXR's fixed-size attribute types. OpenEXR reads
// these many bytes whatever size the attribute declares, so a declared size
// that differs would make it read the rest of the header from elsewhere.
std::uint64_t fixed_attribute_size(const std::string& type) {
  static const std::map<std::string, std::uint64_t> sizes = {
      {"box2i", 16},      {"box2f", 16},   {"chromaticities", 32},
      {"compression", 1}, {"double", 8},   {"envmap", 1},
      {"float", 4},       {"int", 4},      {"keycode", 28},
      {"lineOrder", 1},   {"m33f", 36},    {"m33d", 72},
      {"m44f", 64},       {"m44d", 128},   {"rational", 8},
      {"tiledesc", 9},    {"timecode", 8}, {"v2i", 8},
      {"v2f", 8},         {"v2d", 16},     {"v3i", 12},
      {"v3f", 12},        {"v3d", 24},     {"deepImageState", 1}};
  const auto it = sizes.find(type);
  return it == sizes.end() ? 0 : it->second;
}

// Walks an OpenEXR header before OpenEXR reads it, which allocates what each
// attribute and the data window claim: magic, version flags, then attributes
// (name, type, int32 size, value) up to an empty name. Every value must be
// what OpenEXR will read there: fixed-size types of their size, channel
// lists, string vectors and previews that fill their declared size exactly,
// all within the file. Refuses multi-part or deep files, types OpenEXR would
// decompress (idmanifest), and a data window with sides beyond kMaxImageSide
// or more `values` of `value_bytes` per pixel than the file can hold.
void check_exr_header(const fs::path& path, std::size_t values, std::size_t value_bytes) {
  const std::uint64_t size = fs::file_size(path);
  std::ifstream in(path, std::ios::binary);
  const auto fail = [&](const std::string& what) { throw Error(path.string() + ": damaged OpenEXR header: " + what); };
  unsigned char start[8];
  if (!in.read(reinterpret_cast<char*>(start), 8)) fail("shorter than 8 bytes");
  if (start[0] != 0x76 || start[1] != 0x2f || start[2] != 0x31 || start[3] != 0x01) fail("no OpenEXR magic number");
  if (start[5] & 0x18) fail("a deep or multi-part file; expected one scanline or tiled image");
  const std::size_t max_name = (start[5] & 0x04) ? 255 : 31;
  const auto read_name = [&](const char* what) {
    std::string name;
    for (char c; in.get(c) && c != '\0';) {
      name.push_back(c);
      if (name.size() > max_name) fail(std::string(what) + " longer than " + std::to_string(max_name) + " bytes");
    }
    if (!in) fail(std::string("truncated in ") + what);
    return name;
  };
  const auto read_i32 = [&](const std::string& where) {
    std::int32_t v = 0;
    if (!in.read(reinterpret_cast<char*>(&v), 4)) fail("truncated in " + where);
    return v;
  };
  bool window = false;
  for (int attributes = 0;; ++attributes) {
    if (attributes > 1024) fail("more than 1024 attributes");
    const std::string name = read_name("an attribute name");
    if (name.empty()) break;
    const std::string type = read_name("an attribute type");
    const std::int32_t length = read_i32("attribute '" + name + "'");
    const std::uint64_t at = std::uint64_t(in.tellg());
    const std::string what = "attribute '" + name + "' (" + type + ")";
    if (length < 0 || std::uint64_t(length) > size - at)
      fail(what + " claims " + std::to_string(length) + " bytes, " + std::to_string(size - at) + " remain in the file");
    const std::uint64_t end = at + std::uint64_t(length);
    const auto consumed = [&] { return std::uint64_t(in.tellg()) - at; };
    if (const std::uint64_t fixed = fixed_attribute_size(type); fixed != 0 && std::uint64_t(length) != fixed)
      fail(what + " declares " + std::to_string(length) + " bytes, its type has " + std::to_string(fixed));
    if (type == "idmanifest") fail(what + ": compressed manifests are not read");
    if (type == "chlist") {
      for (int channels = 0;; ++channels) {
        if (channels > 1024) fail(what + ": more than 1024 channels");
        const std::string channel = read_name("a channel name");
        if (channel.empty()) break;
        in.seekg(16, std::ios::cur);  // pixel type, pLinear, reserved, x and y sampling
        if (!in || consumed() > std::uint64_t(length)) fail(what + ": a channel reaches past its size");
      }
      if (consumed() != std::uint64_t(length)) fail(what + ": the list does not fill its size");
    } else if (type == "stringvector") {
      while (consumed() < std::uint64_t(length)) {
        const std::int32_t n = read_i32(what);
        if (n < 0 || consumed() + std::uint64_t(n) > std::uint64_t(length))
          fail(what + ": a string reaches past its size");
        in.seekg(n, std::ios::cur);
      }
      if (consumed() != std::uint64_t(length)) fail(what + ": the strings do not fill its size");
    } else if (type == "preview") {
      if (length < 8) fail(what + ": shorter than its width and height");
      const std::uint64_t w = std::uint32_t(read_i32(what)), h = std::uint32_t(read_i32(what));
      if (w > kMaxImageSide || h > kMaxImageSide || 8 + 4 * w * h != std::uint64_t(length))
        fail(what + ": a " + std::to_string(w) + " x " + std::to_string(h) + " preview does not fill its size");
    } else if (name == "dataWindow" && type == "box2i") {
      std::int32_t box[4];
      if (!in.read(reinterpret_cast<char*>(box), 16)) fail("truncated in attribute 'dataWindow'");
      const std::int64_t w = std::int64_t(box[2]) - box[0] + 1, h = std::int64_t(box[3]) - box[1] + 1;
      if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide)
        throw Error(path.string() + ": data window of " + std::to_string(w) + " x " + std::to_string(h) +
                    " pixels, expected sides of 1 to " + std::to_string(kMaxImageSide));
      if (std::uint64_t(w) * std::uint64_t(h) * values * value_bytes > pixel_bytes_bound(size))
        throw Error(path.string() + ": data window of " + std::to_string(w) + " x " + std::to_string(h) +
                    " pixels is more than a file of " + std::to_string(size) + " bytes can hold (damaged header?)");
      window = true;
    }
    in.clear();
    in.seekg(std::streamoff(end));
  }
  if (!window) fail("no data window");
}

// The picture formats biscale reads, told by their signatures; OpenCV would
// hand anything else to whichever of its many decoders claims it.
enum class PictureFormat { png, jpeg, tiff };

// A picture's size as its header gives it (PNG's IHDR, a JPEG's frame
// header, a TIFF's first directory), checked as an EXR header is, before a
// decoder allocates what it claims.
void check_picture_header(const fs::path& path) {
  const std::string where = path.string();
  const std::uint64_t size = fs::file_size(path);
  std::ifstream in(path, std::ios::binary);
  // n bytes at `at`, or none where the file ends first.
  std::vector<unsigned char> b;
  const auto read_at = [&](std::uint64_t at, std::size_t n) {
    b.assign(n, 0);
    if (at + n > size) return false;
    in.clear();
    in.seekg(std::streamoff(at));
    return bool(in.read(reinterpret_cast<char*>(b.data()), std::streamsize(n)));
  };
  const auto be = [&](std::size_t at, int n) {
    std::uint32_t v = 0;
    for (int k = 0; k < n; ++k) v = v << 8 | b[at + std::size_t(k)];
    return v;
  };
  PictureFormat format;
  std::uint64_t w = 0, h = 0;
  double bytes_per_pixel = 0.0;  // a TIFF may claim any sample count and depth
  if (!read_at(0, 8)) throw Error(where + ": not a PNG, JPEG or TIFF picture (" + std::to_string(size) + " bytes)");
  if (std::memcmp(b.data(), "\x89PNG\r\n\x1a\n", 8) == 0) {
    format = PictureFormat::png;
    if (read_at(16, 10)) {
      w = be(0, 4);
      h = be(4, 4);
      const std::uint64_t samples = b[9] == 2 ? 3 : b[9] == 4 ? 2 : b[9] == 6 ? 4 : 1;
      bytes_per_pixel = double(samples) * double(std::max<unsigned>(b[8], 8)) / 8.0;
    }
  } else if (b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) {
    format = PictureFormat::jpeg;
    // Marker segments up to the first frame header (SOF0..SOF15 but DHT,
    // JPG and DAC), which gives the height, width and components.
    for (std::uint64_t at = 2; read_at(at, 4) && b[0] == 0xFF;) {
      const unsigned marker = b[1];
      const std::uint64_t length = be(2, 2);
      if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
        if (read_at(at + 5, 5)) {
          h = be(0, 2);
          w = be(2, 2);
          bytes_per_pixel = b[4];  // components of 8 bits (12-bit JPEGs decode to 8)
        }
        break;
      }
      if (length < 2) break;
      at += 2 + length;
    }
  } else if (std::memcmp(b.data(), "II*\0", 4) == 0 || std::memcmp(b.data(), "MM\0*", 4) == 0) {
    format = PictureFormat::tiff;
    const bool little = b[0] == 'I';
    const auto num = [&](std::size_t at, int n) {
      std::uint32_t v = 0;
      for (int k = 0; k < n; ++k) v |= std::uint32_t(b[at + std::size_t(k)]) << (8 * (little ? k : n - 1 - k));
      return v;
    };
    // The first image file directory, wherever in the file it lies.
    const std::uint64_t ifd = num(4, 4);
    std::uint64_t samples = 1, bits = 8;
    if (read_at(ifd, 2)) {
      const std::uint64_t entries = num(0, 2);
      if (read_at(ifd + 2, std::size_t(12 * entries)))
        for (std::size_t e = 0; e < entries; ++e) {
          const std::size_t at = 12 * e;
          const unsigned tag = num(at, 2), type = num(at + 2, 2);
          const std::uint32_t value = type == 3 ? num(at + 8, 2) : num(at + 8, 4);  // SHORT or LONG
          if (tag == 256) w = value;
          if (tag == 257) h = value;
          if (tag == 258 && num(at + 4, 4) == 1) bits = value;
          if (tag == 277) samples = value;
        }
    }
    bytes_per_pixel = double(samples) * double(std::max<std::uint64_t>(bits, 8)) / 8.0;
  } else {
    throw Error(where + ": not a PNG, JPEG or TIFF picture");
  }
  const char* name = format == PictureFormat::png ? "PNG" : format == PictureFormat::jpeg ? "JPEG" : "TIFF";
  if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide)
    throw Error(where + ": " + name + " of " + std::to_string(w) + " x " + std::to_string(h) +
                " pixels, expected sides of 1 to " + std::to_string(kMaxImageSide));
  if (double(w) * double(h) * std::max(bytes_per_pixel, 1.0) > double(pixel_bytes_bound(fs::file_size(path))))
    throw Error(where + ": " + name + " of " + std::to_string(w) + " x " + std::to_string(h) +
                " pixels is more than a file of " + std::to_string(fs::file_size(path)) +
                " bytes can hold (damaged header?)");
}

template <typename T>
Image<T> read_exr_impl(const fs::path& path, const std::vector<std::string>& names, ExrAttributes* attributes) {
  require_regular_file(path);
  check_exr_header(path, names.size(), sizeof(T));
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i dw = header.dataWindow();
    const int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;  // checked above
    Image<T> image(w, h, int(names.size()));
    Imf::FrameBuffer fb;
    const std::size_t xs = sizeof(T) * image.channels;
    for (int c = 0; c < image.channels; ++c) {
      const Imf::Channel* ch = header.channels().findChannel(names[c]);
      if (!ch) throw Error(path.string() + ": missing channel '" + names[c] + "'");
      // OpenEXR converts half to float on reading; nothing converts to uint.
      const bool convertible = pixel_type<T>() == Imf::FLOAT && ch->type == Imf::HALF;
      if (ch->type != pixel_type<T>() && !convertible)
        throw Error(path.string() + ": channel '" + names[c] + "' has type " +
                    (ch->type == Imf::UINT   ? "uint"
                     : ch->type == Imf::HALF ? "half"
                                             : "float") +
                    ", expected " + (pixel_type<T>() == Imf::UINT ? "uint" : "float"));
      // OpenEXR addresses pixels by absolute data-window coordinates, so the
      // slice's base lies the window's origin before the buffer: computed in
      // integers, since for a window far from the origin that address lies
      // outside any object (and may wrap), which pointer arithmetic may not.
      const std::uintptr_t origin =
          (std::uintptr_t(std::intptr_t(dw.min.x)) + std::uintptr_t(std::intptr_t(dw.min.y)) * std::uintptr_t(w)) *
          std::uintptr_t(xs);
      char* base = reinterpret_cast<char*>(reinterpret_cast<std::uintptr_t>(image.data.data() + c) - origin);
      fb.insert(names[c], Imf::Slice(pixel_type<T>(), base, xs, xs * w));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    if (attributes) {
      attributes->clear();
      for (auto it = header.begin(); it != header.end(); ++it)
        if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
          (*attributes)[it.name()] = s->value();
    }
    return image;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(path.string() + ": not a readable OpenEXR file (" + e.what() + ")");
  }
}

}  // namespace

void write_exr(const fs::path& path, const ImageF& image, const std::vector<std::string>& names,
               const ExrAttributes& attributes, ExrCompression compression) {
  write_exr_impl(path, image, names, attributes, compression);
}
void write_exr(const fs::path& path, const ImageU32& image, const std::vector<std::string>& names,
               const ExrAttributes& attributes, ExrCompression compression) {
  write_exr_impl(path, image, names, attributes, compression);
}
ImageF read_exr_float(const fs::path& path, const std::vector<std::string>& names, ExrAttributes* a) {
  return read_exr_impl<float>(path, names, a);
}
ImageU32 read_exr_uint(const fs::path& path, const std::vector<std::string>& names, ExrAttributes* a) {
  return read_exr_impl<std::uint32_t>(path, names, a);
}

ImageF read_picture(const fs::path& path) {
  require_regular_file(path);
  check_picture_header(path);
  cv::Mat m;
  try {
    m = cv::imread(path.string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  } catch (const cv::Exception& e) {
    throw Error(path.string() + ": not a readable image (" + e.err + ")");
  }
  if (m.empty()) throw Error(path.string() + ": not a readable image (PNG, JPEG or TIFF)");
  double scale;
  switch (m.depth()) {
    case CV_8U:
      scale = 1.0 / 255.0;
      break;
    case CV_16U:
      scale = 1.0 / 65535.0;
      break;
    default:
      throw Error(path.string() + ": expected an 8- or 16-bit image");
  }
  cv::Mat rgb;
  switch (m.channels()) {
    case 1:
      rgb = m;
      break;
    case 3:
      cv::cvtColor(m, rgb, cv::COLOR_BGR2RGB);
      break;
    case 4:
      cv::cvtColor(m, rgb, cv::COLOR_BGRA2RGB);
      break;
    default:
      throw Error(path.string() + ": unsupported channel count " + std::to_string(m.channels()));
  }
  cv::Mat f;
  rgb.convertTo(f, CV_32F, scale);
  ImageF image(f.cols, f.rows, f.channels());
  for (int y = 0; y < f.rows; ++y) std::copy_n(f.ptr<float>(y), std::size_t(f.cols) * f.channels(), &image.at(0, y));
  return image;
}

ImageF resize_image(const ImageF& image, int width, int height) {
  if (width <= 0 || height <= 0) throw Error("resize: target size must be positive");
  const cv::Mat src(image.height, image.width, CV_32FC(image.channels), const_cast<float*>(image.data.data()));
  cv::Mat dst;
  const bool shrink = width < image.width || height < image.height;
  cv::resize(src, dst, cv::Size(width, height), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  ImageF out(width, height, image.channels);
  for (int y = 0; y < height; ++y) std::copy_n(dst.ptr<float>(y), std::size_t(width) * image.channels, &out.at(0, y));
  return out;
}

double srgb_to_linear(double v) { return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4); }
double linear_to_srgb(double v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055; }

ImageF srgb8_to_linear(const ImageU8& srgb) {
  std::array<float, 256> table;
  for (int v = 0; v < 256; ++v) table[std::size_t(v)] = float(srgb_to_linear(v / 255.0));
  ImageF out(srgb.width, srgb.height, srgb.channels);
  for (std::size_t k = 0; k < srgb.data.size(); ++k) out.data[k] = table[srgb.data[k]];
  return out;
}

ImageU8 detector_grey(const ImageF& image) {
  std::vector<float> luminance(std::size_t(image.width) * std::size_t(image.height));
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      float v = image.at(x, y, 0);
      if (image.channels >= 3)
        v = 0.2126f * image.at(x, y, 0) + 0.7152f * image.at(x, y, 1) + 0.0722f * image.at(x, y, 2);
      luminance[std::size_t(y) * std::size_t(image.width) + std::size_t(x)] =
          std::isfinite(v) ? std::max(v, 0.0f) : 0.0f;
    }
  ImageU8 out(image.width, image.height, 1);
  if (luminance.empty()) return out;
  std::vector<float> sorted = luminance;
  const std::size_t k = std::min(sorted.size() - 1, std::size_t(0.99 * double(sorted.size())));
  std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(k), sorted.end());
  const float white = sorted[k] > 0.0f ? sorted[k] : 1.0f;
  for (std::size_t p = 0; p < luminance.size(); ++p)
    out.data[p] = cv::saturate_cast<std::uint8_t>(255.0f * luminance[p] / white);
  return out;
}

namespace {

void write_encoded_png(const fs::path& path, const cv::Mat& m) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", m, bytes)) throw Error(path.string() + ": PNG encoding failed");
  write_file_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    out.close();
    if (!out) throw Error(path.string() + ": write failed");
  });
}

}  // namespace

void write_png(const fs::path& path, const ImageF& linear, double exposure) {
  if (linear.channels != 1 && linear.channels != 3)
    throw Error(path.string() + ": internal error: PNG needs 1 or 3 channels");
  cv::Mat m(linear.height, linear.width, linear.channels == 3 ? CV_8UC3 : CV_8UC1);
  for (int y = 0; y < linear.height; ++y) {
    auto* row = m.ptr<unsigned char>(y);
    for (int x = 0; x < linear.width; ++x)
      for (int c = 0; c < linear.channels; ++c) {
        // OpenCV stores BGR.
        const int dst = linear.channels == 3 ? 2 - c : 0;
        const double v = std::clamp(double(linear.at(x, y, c)) * exposure, 0.0, 1.0);
        row[x * linear.channels + dst] = static_cast<unsigned char>(std::lround(linear_to_srgb(v) * 255.0));
      }
  }
  write_encoded_png(path, m);
}

void write_heat_map_png(const fs::path& path, const ImageF& values, double max_value, const std::string& unit_format) {
  if (values.channels != 1 || values.width < 1 || values.height < 1)
    throw Error(path.string() + ": internal error: a heat map needs one channel of at least one pixel");
  if (!(max_value > 0.0) || !std::isfinite(max_value))
    throw Error(path.string() + ": internal error: a heat map's scale must be positive, not " +
                std::to_string(max_value));
  // Small maps are enlarged (whole pixels) so that each input pixel stays visible.
  const int scale = std::max(1, 512 / std::max(values.width, values.height));
  const int w = values.width * scale, h = values.height * scale;
  const int bar_w = 20, gap = 12, label_w = 84, height = std::max(h, 200);
  cv::Mat grey(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double v = values.at(x / scale, y / scale);
      grey.at<unsigned char>(y, x) =
          std::isfinite(v) ? static_cast<unsigned char>(std::lround(255.0 * std::clamp(v / max_value, 0.0, 1.0))) : 255;
    }
  cv::Mat bar(height, bar_w, CV_8UC1);
  for (int y = 0; y < height; ++y) bar.row(y).setTo(255 - std::lround(255.0 * y / std::max(1, height - 1)));
  cv::Mat map_colour, bar_colour;
  cv::applyColorMap(grey, map_colour, cv::COLORMAP_VIRIDIS);
  cv::applyColorMap(bar, bar_colour, cv::COLORMAP_VIRIDIS);
  cv::Mat canvas(height, w + gap + bar_w + label_w, CV_8UC3, cv::Scalar(32, 32, 32));
  map_colour.copyTo(canvas(cv::Rect(0, 0, w, h)));
  bar_colour.copyTo(canvas(cv::Rect(w + gap, 0, bar_w, height)));
  for (int k = 0; k <= 4; ++k) {
    const double v = max_value * (1.0 - k / 4.0);
    const int y = std::clamp(int(std::lround(k / 4.0 * (height - 1))), 10, height - 4);
    char text[64];
    std::snprintf(text, sizeof text, unit_format.c_str(), v);
    cv::putText(canvas, text, cv::Point(w + gap + bar_w + 6, y), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(235, 235, 235), 1, cv::LINE_AA);
  }
  write_encoded_png(path, canvas);
}

}  // namespace biscale
