#pragma once
// Images and their files: OpenEXR for linear data (float and uint channels,
// with string attributes), 8-bit PNG/JPEG through OpenCV for pictures.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "biscale/core/geometry.hpp"

namespace biscale {

/// A row-major image with interleaved channels; pixel (x, y), x to the right,
/// y downwards, as in every image file.
template <typename T>
struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<T> data;

  Image() = default;
  Image(int w, int h, int c, T fill = T{}) : width(w), height(h), channels(c), data(std::size_t(w) * h * c, fill) {}

  T& at(int x, int y, int c = 0) { return data[(std::size_t(y) * width + x) * channels + c]; }
  const T& at(int x, int y, int c = 0) const { return data[(std::size_t(y) * width + x) * channels + c]; }
  bool operator==(const Image&) const = default;
};

using ImageF = Image<float>;
using ImageU32 = Image<std::uint32_t>;
using ImageU8 = Image<std::uint8_t>;
using ExrAttributes = std::map<std::string, std::string>;

/// ZIP suits smooth maps; noisy measurements do not compress, and writing
/// them uncompressed is an order of magnitude faster.
enum class ExrCompression { zip, none };

/// Writes an OpenEXR file (lossless) atomically with the given channel names
/// (as many as image.channels) and string attributes.
void write_exr(const std::filesystem::path& path, const ImageF& image, const std::vector<std::string>& channel_names,
               const ExrAttributes& attributes = {}, ExrCompression compression = ExrCompression::zip);
void write_exr(const std::filesystem::path& path, const ImageU32& image, const std::vector<std::string>& channel_names,
               const ExrAttributes& attributes = {}, ExrCompression compression = ExrCompression::zip);

/// The longest side an image read by biscale may have.
inline constexpr int kMaxImageSide = 65536;

/// Reads the named channels of an OpenEXR file (float or half channels as
/// float; uint channels as uint); throws biscale::Error naming the file and
/// the missing or mistyped channel. String attributes are returned in
/// `attributes`. The header is checked before anything is allocated: every
/// attribute within the file, sides of at most kMaxImageSide, and no more
/// pixels than the file's size can hold under any lossless compression.
ImageF read_exr_float(const std::filesystem::path& path, const std::vector<std::string>& channel_names,
                      ExrAttributes* attributes = nullptr);
ImageU32 read_exr_uint(const std::filesystem::path& path, const std::vector<std::string>& channel_names,
                       ExrAttributes* attributes = nullptr);

/// Reads an 8- or 16-bit PNG, JPEG or TIFF picture as values in [0, 1]
/// without any colour transform; RGB order; grey images have one channel.
ImageF read_picture(const std::filesystem::path& path);

/// Resamples with area averaging (downscaling) or bilinear (upscaling).
ImageF resize_image(const ImageF& image, int width, int height);

/// sRGB transfer functions (IEC 61966-2-1).
double srgb_to_linear(double v);
double linear_to_srgb(double v);

/// An 8-bit sRGB picture (any channels) in linear light, for write_png:
/// what drawing in display values (plots, labels) hands back to the core.
ImageF srgb8_to_linear(const ImageU8& srgb);

/// 8-bit grey for feature detectors (chart fiducials, calibration boards):
/// the luminance of a linear image (its one channel, or Rec. 709 weights of
/// RGB), scaled so that its 99th percentile is white whatever the exposure;
/// negative and non-finite values become black.
ImageU8 detector_grey(const ImageF& image);

/// Writes linear RGB (or grey) as an 8-bit sRGB PNG after multiplying by
/// `exposure`; values are clamped to [0, 1]. Written atomically.
void write_png(const std::filesystem::path& path, const ImageF& linear, double exposure = 1.0);

/// Writes a one-channel map of values as a colour-mapped 8-bit PNG (viridis,
/// 0 to `max_value`, larger values saturate; non-finite ones are yellow),
/// with a colour bar whose labels are printf(`unit_format`, value), e.g.
/// per-pixel errors. Small maps are enlarged by whole pixels. Written atomically.
void write_heat_map_png(const std::filesystem::path& path, const ImageF& values, double max_value,
                        const std::string& unit_format);

}  // namespace biscale
