#pragma once
// The ink chart of paper Sec. 5: every combination of L levels of each ink
// channel (8^4 = 4096 for R, G, B, W) as square tiles, 20 x 20 pixels each,
// 64 x 64 tiles, 1280 x 1280 pixels for a 10 cm x 10 cm print; optionally
// shuffled, with repeated control tiles, and with ArUco fiducials in a margin
// so that a captured frame can be registered automatically.
//
// Chart coordinates (chart.json, docs/formats.md): millimetres, origin at the
// bottom-left corner of the printed image, +x to the right, +y towards the top
// edge, +z out of the chart (its normal). Pixel rectangles use image
// coordinates: pixel (i, j) covers [i, i+1) x [j, j+1), j downwards.
#include <array>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "biscale/charts/ink_image.hpp"
#include "biscale/charts/ink_set.hpp"

namespace biscale::charts {

/// Tiles repeated across the chart to check uniformity (base coat only, full
/// white, ...).
struct ControlTile {
  std::string name;
  std::vector<int> levels;  ///< one level per ink channel
  int count = 1;
};

struct InkChartOptions {
  InkSet inks;
  int tile_px = 20;
  /// Measurement interior: the tile minus this many pixels on each side,
  /// away from ink bleed and blur at tile edges.
  int inset_px = 4;
  /// Printing resolution; the default makes 1280 pixels 100 mm.
  double dpi = 1280.0 / (100.0 / 25.4);
  bool randomize = false;
  std::uint64_t seed = 1;
  std::vector<ControlTile> controls;
  bool fiducials = true;
  int marker_px = 48;  ///< ArUco marker side, black border included
  /// Marker inks: dark modules get all non-white channels at full coverage,
  /// light modules the channel named here at full coverage (if present).
  std::string light_ink = "W";
  /// Throws biscale::Error naming the field that is out of range.
  void validate() const;
};

struct PixelRect {
  int x = 0, y = 0, width = 0, height = 0;
  Eigen::Vector2d centre() const { return {x + 0.5 * width, y + 0.5 * height}; }
};

struct ChartTile {
  int index = 0;             ///< position in chart.json
  int col = 0, row = 0;      ///< grid cell, row 0 at the top
  std::string kind;          ///< "combination" or "control"
  std::string control;       ///< the control's name, for controls
  std::vector<int> levels;   ///< per ink channel
  PixelRect rect, interior;  ///< in image pixels
};

struct Fiducial {
  int id = 0;
  PixelRect rect;
  /// Outer corners in mm, in OpenCV's order: top-left, top-right,
  /// bottom-right, bottom-left (as seen in the image).
  std::array<Eigen::Vector2d, 4> corners_mm;
};

struct InkChart {
  InkChartOptions options;
  int cols = 0, rows = 0;
  int margin_px = 0;
  int width_px = 0, height_px = 0;
  std::vector<ChartTile> tiles;
  std::vector<Fiducial> fiducials;

  double pixel_mm() const { return 25.4 / options.dpi; }
  /// Image coordinates (pixel edges) to chart millimetres.
  Eigen::Vector2d to_mm(const Eigen::Vector2d& px) const {
    return {px.x() * pixel_mm(), (height_px - px.y()) * pixel_mm()};
  }
  Eigen::Vector2d to_px(const Eigen::Vector2d& mm) const {
    return {mm.x() / pixel_mm(), height_px - mm.y() / pixel_mm()};
  }
};

/// Lays out a chart. Throws biscale::Error for bad options: an invalid ink set,
/// tiles with no interior left, bad control levels, a chart whose image would
/// not fit in memory (over 1 GiB).
InkChart layout_ink_chart(const InkChartOptions& options);

/// The printer image: per-channel ink coverage of every tile and fiducial.
InkImage render_ink_image(const InkChart& chart);

/// An approximate linear-RGB picture of the printed chart for people to look
/// at: silver base coat, colour inks as filters, white ink as a diffuse
/// coating. Not a measurement.
ImageF render_preview(const InkChart& chart, const InkImage& inks);

/// The versioned manifest (docs/formats.md, "ink chart").
nlohmann::json chart_manifest(const InkChart& chart);
/// Reads and validates chart.json.
InkChart read_chart_manifest(const std::filesystem::path& path);

/// Writes chart.tif, preview.png and chart.json into `dir` atomically.
void write_ink_chart(const std::filesystem::path& dir, const InkChart& chart, bool overwrite);

}  // namespace biscale::charts
