#pragma once
// Images for the UV printer: 8-bit ink coverage per channel (0 = no ink,
// 255 = full), not display RGB. Stored as multi-channel TIFF with the
// separated photometric interpretation, the ink names in InkNames, and the
// printing resolution in the resolution tags.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "biscale/core/image_io.hpp"

namespace biscale::charts {

struct InkImage {
  std::vector<std::string> channels;  ///< one name per channel, e.g. R, G, B, W
  Image<std::uint8_t> coverage;       ///< coverage.channels == channels.size()
  double dpi = 0.0;                   ///< printing resolution, pixels per inch

  double pixel_pitch_mm() const { return 25.4 / dpi; }
};

/// Written atomically, lossless (deflate). Throws biscale::Error on
/// inconsistent input or a write failure.
void write_ink_tiff(const std::filesystem::path& path, const InkImage& image);
/// Throws biscale::Error naming the file unless it is an 8-bit separated TIFF
/// with ink names and a resolution.
InkImage read_ink_tiff(const std::filesystem::path& path);

/// Checks that an image carries exactly these ink channels, in order.
void require_channels(const InkImage& image, const std::vector<std::string>& channels, const std::string& where);

/// Moves the content by (dx, dy) pixels (+x right, +y down); uncovered pixels
/// get no ink.
InkImage shift_ink_image(const InkImage& image, int dx, int dy);

}  // namespace biscale::charts
