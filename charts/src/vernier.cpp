#include "biscale/charts/vernier.hpp"

#include "biscale/core/error.hpp"

namespace biscale::charts {

void VernierOptions::validate() const {
  if (marks < 1 || marks > 1000) throw Error("vernier: marks must be 1..1000, got " + std::to_string(marks));
  if (colour_interval_px < 2 || geometry_interval_px != colour_interval_px + 1)
    throw Error("vernier: the geometry interval must be the colour interval plus one pixel (got " +
                std::to_string(geometry_interval_px) + " and " + std::to_string(colour_interval_px) + ")");
  if (bar_width_px < 1 || bar_width_px >= colour_interval_px)
    throw Error("vernier: bars of " + std::to_string(bar_width_px) + " px must be narrower than the " +
                std::to_string(colour_interval_px) + " px interval");
  if (bar_length_px < 4 || bar_length_px > 10000) throw Error("vernier: bar length must be 4..10000 px");
  if (margin_px < 0) throw Error("vernier: the margin cannot be negative");
  if (!(dpi > 0.0)) throw Error("vernier: the printer resolution must be positive");
  if (!(ridge_height_mm > 0.0)) throw Error("vernier: the ridge height must be positive");
}

std::vector<VernierMark> vernier_marks(const VernierOptions& options, int interval_px) {
  options.validate();
  std::vector<VernierMark> marks;
  for (int k = -options.marks; k <= options.marks; ++k)
    marks.push_back(
        {k, options.origin_px() + k * interval_px, k % 5 == 0 ? options.bar_length_px * 3 / 2 : options.bar_length_px});
  return marks;
}

nlohmann::json vernier_geometry(const VernierOptions& options) {
  const double mm = 25.4 / options.dpi;
  nlohmann::json bars = nlohmann::json::array();
  for (const VernierMark& m : vernier_marks(options, options.geometry_interval_px))
    bars.push_back({{"number", m.number}, {"offset_mm", m.position_px * mm}, {"length_mm", m.length_px * mm}});
  return {{"format", "biscale-vernier-geometry"},
          {"version", 1},
          {"dpi", options.dpi},
          {"pixel_mm", mm},
          {"interval_px", options.geometry_interval_px},
          {"colour_interval_px", options.colour_interval_px},
          {"origin_px", options.origin_px()},
          {"extent_mm", options.extent_px() * mm},
          {"bar_width_mm", options.bar_width_px * mm},
          {"ridge_height_mm", options.ridge_height_mm},
          {"axes", {{"x", bars}, {"y", bars}}},
          {"reading",
           "aligned mark n on an axis: the UV print lies n printer pixels along +axis of the height field; "
           "biscale register shifts the ink image by -n"}};
}

InkImage vernier_colour_image(const VernierOptions& options, const std::vector<std::string>& channels,
                              const std::string& light_ink, bool along_x) {
  const std::vector<VernierMark> marks = vernier_marks(options, options.colour_interval_px);
  const int across = options.bar_length_px * 3 / 2 + 2 * options.margin_px;
  const int nc = int(channels.size());
  InkImage image;
  image.channels = channels;
  image.dpi = options.dpi;
  image.coverage = along_x ? Image<std::uint8_t>(options.extent_px(), across, nc, 0)
                           : Image<std::uint8_t>(across, options.extent_px(), nc, 0);
  for (const VernierMark& m : marks)
    for (int a = m.position_px; a < m.position_px + options.bar_width_px; ++a)
      for (int b = options.margin_px; b < options.margin_px + m.length_px; ++b)
        for (int c = 0; c < nc; ++c) {
          const std::uint8_t v = channels[c] == light_ink ? 0 : 255;
          if (along_x)
            image.coverage.at(a, b, c) = v;
          else
            image.coverage.at(b, a, c) = v;
        }
  return image;
}

Eigen::Vector2i registration_shift(int mark_x, int mark_y, const VernierOptions& options) {
  options.validate();
  for (const auto& [axis, mark] : {std::pair{"x", mark_x}, std::pair{"y", mark_y}})
    if (mark < -options.marks || mark > options.marks)
      throw Error(std::string("register: the aligned ") + axis + " mark " + std::to_string(mark) +
                  " is outside the scale's -" + std::to_string(options.marks) + ".." + std::to_string(options.marks));
  return {-mark_x, -mark_y};
}

}  // namespace biscale::charts
