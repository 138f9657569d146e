#pragma once
// Printer registration by Vernier scales (paper Sec. 5, "Printer
// Registration"): a geometry scale with an 11-pixel interval is fabricated
// along the sides of the height-field block, and a colour scale with a
// 10-pixel interval is printed over it. Mark k of the geometry scale sits at
// O + 11 k, mark k of the colour scale at O + 10 k + s when the UV print lands
// s pixels off; they coincide at k = s, so the number of the aligned mark is
// the offset in printer pixels.
//
// Axes are those of the ink image: x to the right, y downwards. Mark numbers
// run from -marks to +marks and increase along the axis.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "biscale/charts/ink_image.hpp"

namespace biscale::charts {

struct VernierOptions {
  int marks = 10;                 ///< marks numbered -marks..marks on each scale
  int geometry_interval_px = 11;  ///< the height field's scale
  int colour_interval_px = 10;    ///< the UV print's scale
  double dpi = 1440.0;            ///< the UV printer's resolution
  int bar_width_px = 2;
  int bar_length_px = 40;        ///< every fifth mark (and 0) is half as long again
  int margin_px = 16;            ///< blank space around a scale
  double ridge_height_mm = 0.3;  ///< relief of the geometry scale's bars

  /// Throws biscale::Error for intervals that do not differ by one pixel,
  /// bars wider than the colour interval, and other impossible scales.
  void validate() const;
  /// Where mark 0 sits along the axis, in pixels from the scale's start edge
  /// (the same for both scales).
  int origin_px() const { return margin_px + marks * geometry_interval_px; }
  /// Length of a scale along its axis, in pixels (both scales).
  int extent_px() const { return origin_px() + marks * geometry_interval_px + bar_width_px + margin_px; }
};

struct VernierMark {
  int number = 0;
  int position_px = 0;  ///< leading edge of the bar along the axis
  int length_px = 0;    ///< across the axis
};

/// The marks of a scale with the given interval.
std::vector<VernierMark> vernier_marks(const VernierOptions& options, int interval_px);

/// The geometry scale as data for the mesh writer (docs/formats.md,
/// "Vernier geometry"): bar positions along the x and y sides in mm.
nlohmann::json vernier_geometry(const VernierOptions& options);

/// The colour scale as an ink image: bars of full coverage of every channel
/// except `light_ink`, along x (`along_x`) or along y.
InkImage vernier_colour_image(const VernierOptions& options, const std::vector<std::string>& channels,
                              const std::string& light_ink, bool along_x);

/// The shift that registers the ink image to the height field, given the
/// numbers of the aligned marks read along x and y: (-mark_x, -mark_y)
/// pixels. Throws biscale::Error for a mark outside the scale.
Eigen::Vector2i registration_shift(int mark_x, int mark_y, const VernierOptions& options);

}  // namespace biscale::charts
