#include "biscale/charts/ink_chart.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/aruco.hpp>
#include <random>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace biscale::charts {
namespace {

constexpr const char* kFormat = "biscale-ink-chart";
constexpr int kVersion = 1;
constexpr std::size_t kMaxImageBytes = std::size_t(1) << 30;

// A uniform integer in [0, n) from a 64-bit engine, by rejection, so that the
// shuffle is the same on every platform (std::uniform_int_distribution and
// std::shuffle are implementation-defined).
std::uint64_t bounded(std::mt19937_64& rng, std::uint64_t n) {
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % n;
  std::uint64_t v;
  do v = rng();
  while (v >= limit);
  return v % n;
}

struct Item {
  std::string kind, control;
  std::vector<int> levels;
};

void place_fiducials(InkChart& chart) {
  const int s = chart.options.marker_px, gap = s / 4;
  const int x0 = gap, x2 = chart.width_px - gap - s, x1 = (chart.width_px - s) / 2;
  const int y0 = gap, y2 = chart.height_px - gap - s, y1 = (chart.height_px - s) / 2;
  // Mid-side markers only where they keep a quiet zone from the corner ones.
  const bool mid_x = x1 - (x0 + s) >= 2 * gap, mid_y = y1 - (y0 + s) >= 2 * gap;
  std::vector<std::pair<int, int>> at{{x0, y0}};
  if (mid_x) at.emplace_back(x1, y0);
  at.emplace_back(x2, y0);
  if (mid_y) at.emplace_back(x2, y1);
  at.emplace_back(x2, y2);
  if (mid_x) at.emplace_back(x1, y2);
  at.emplace_back(x0, y2);
  if (mid_y) at.emplace_back(x0, y1);
  for (std::size_t k = 0; k < at.size(); ++k) {
    Fiducial f;
    f.id = int(k);
    f.rect = {at[k].first, at[k].second, s, s};
    const double x = f.rect.x, y = f.rect.y;
    f.corners_mm = {chart.to_mm({x, y}), chart.to_mm({x + s, y}), chart.to_mm({x + s, y + s}), chart.to_mm({x, y + s})};
    chart.fiducials.push_back(f);
  }
}

json rect_json(const PixelRect& r) { return {r.x, r.y, r.width, r.height}; }
json rect_mm_json(const InkChart& c, const PixelRect& r) {
  const Eigen::Vector2d lo = c.to_mm({double(r.x), double(r.y + r.height)});
  const Eigen::Vector2d hi = c.to_mm({double(r.x + r.width), double(r.y)});
  return {lo.x(), lo.y(), hi.x(), hi.y()};
}

// Linear-RGB transmittance of a full layer of a colour ink, by its usual name.
Eigen::Array3d ink_filter(const std::string& name) {
  if (name == "R") return {0.85, 0.08, 0.08};
  if (name == "G") return {0.08, 0.75, 0.10};
  if (name == "B") return {0.08, 0.10, 0.80};
  if (name == "C") return {0.05, 0.65, 0.85};
  if (name == "M") return {0.85, 0.05, 0.55};
  if (name == "Y") return {0.90, 0.85, 0.05};
  if (name == "K") return {0.03, 0.03, 0.03};
  return {0.5, 0.5, 0.5};
}

}  // namespace

void InkChartOptions::validate() const {
  const InkChartOptions& o = *this;
  o.inks.validate();
  if (o.tile_px < 2 || o.tile_px > 4096)
    throw Error("ink chart: tile size " + std::to_string(o.tile_px) + " px must be 2..4096");
  if (o.inset_px < 0 || o.tile_px - 2 * o.inset_px < 2)
    throw Error("ink chart: tiles of " + std::to_string(o.tile_px) + " px with an inset of " +
                std::to_string(o.inset_px) + " px leave no measurement interior (at least 2 x 2 px must remain)");
  if (!(o.dpi > 0.0) || o.dpi > 100000.0) throw Error("ink chart: resolution must be in (0, 100000] dpi");
  for (const ControlTile& c : o.controls) {
    if (c.name.empty()) throw Error("ink chart: a control tile needs a name");
    if (c.levels.size() != o.inks.channels.size())
      throw Error("ink chart: control '" + c.name + "' has " + std::to_string(c.levels.size()) +
                  " levels, the ink set has " + std::to_string(o.inks.channels.size()) + " channels");
    for (int l : c.levels)
      if (l < 0 || l >= o.inks.levels)
        throw Error("ink chart: control '" + c.name + "' level " + std::to_string(l) + " is outside 0.." +
                    std::to_string(o.inks.levels - 1));
    if (c.count < 1 || c.count > 100000)
      throw Error("ink chart: control '" + c.name + "' count " + std::to_string(c.count) + " must be 1..100000");
  }
  if (o.fiducials && (o.marker_px < 24 || o.marker_px > 4096))
    throw Error("ink chart: marker size " + std::to_string(o.marker_px) +
                " px must be 24..4096 (6 modules of 4 px at least)");
}

InkChart layout_ink_chart(const InkChartOptions& options) {
  options.validate();
  InkChart chart;
  chart.options = options;
  const InkSet& inks = options.inks;

  std::vector<Item> items;
  const std::size_t n = inks.combination_count();
  items.reserve(n);
  for (std::size_t k = 0; k < n; ++k) items.push_back({"combination", "", inks.combination(k)});
  for (const ControlTile& c : options.controls)
    for (int r = 0; r < c.count; ++r) items.push_back({"control", c.name, c.levels});
  if (options.randomize) {
    std::mt19937_64 rng(options.seed);
    for (std::size_t k = items.size(); k > 1; --k) std::swap(items[k - 1], items[bounded(rng, k)]);
  }

  chart.cols = int(std::ceil(std::sqrt(double(items.size()))));
  chart.rows = int((items.size() + chart.cols - 1) / chart.cols);
  chart.margin_px = options.fiducials ? options.marker_px * 3 / 2 : 0;
  const double w = double(chart.cols) * options.tile_px + 2.0 * chart.margin_px;
  const double h = double(chart.rows) * options.tile_px + 2.0 * chart.margin_px;
  if (w * h * double(inks.channels.size()) > double(kMaxImageBytes) || w > 65535 || h > 65535)
    throw Error("ink chart: the image would be " + std::to_string(std::llround(w)) + " x " +
                std::to_string(std::llround(h)) + " pixels of " + std::to_string(inks.channels.size()) +
                " channels, over the 1 GiB / 65535-pixel limit; use fewer levels or smaller tiles");
  chart.width_px = int(w);
  chart.height_px = int(h);

  const int t = options.tile_px, in = options.inset_px;
  for (std::size_t k = 0; k < items.size(); ++k) {
    ChartTile tile;
    tile.index = int(k);
    tile.col = int(k % chart.cols);
    tile.row = int(k / chart.cols);
    tile.kind = items[k].kind;
    tile.control = items[k].control;
    tile.levels = items[k].levels;
    tile.rect = {chart.margin_px + tile.col * t, chart.margin_px + tile.row * t, t, t};
    tile.interior = {tile.rect.x + in, tile.rect.y + in, t - 2 * in, t - 2 * in};
    chart.tiles.push_back(std::move(tile));
  }
  if (options.fiducials) place_fiducials(chart);
  return chart;
}

InkImage render_ink_image(const InkChart& chart) {
  const InkSet& inks = chart.options.inks;
  const int nc = int(inks.channels.size());
  InkImage image;
  image.channels = inks.channels;
  image.dpi = chart.options.dpi;
  image.coverage = Image<std::uint8_t>(chart.width_px, chart.height_px, nc, 0);
  for (const ChartTile& tile : chart.tiles)
    for (int y = tile.rect.y; y < tile.rect.y + tile.rect.height; ++y)
      for (int x = tile.rect.x; x < tile.rect.x + tile.rect.width; ++x)
        for (int c = 0; c < nc; ++c) image.coverage.at(x, y, c) = inks.level_value(tile.levels[c]);

  if (!chart.fiducials.empty()) {
    const auto light = std::find(inks.channels.begin(), inks.channels.end(), chart.options.light_ink);
    const int light_c = light == inks.channels.end() ? -1 : int(light - inks.channels.begin());
    const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
    const int s = chart.options.marker_px, gap = s / 4;
    for (const Fiducial& f : chart.fiducials) {
      cv::Mat marker;
      cv::aruco::drawMarker(dict, f.id, s, marker, 1);
      for (int y = f.rect.y - gap; y < f.rect.y + s + gap; ++y)
        for (int x = f.rect.x - gap; x < f.rect.x + s + gap; ++x) {
          if (x < 0 || y < 0 || x >= chart.width_px || y >= chart.height_px) continue;
          const bool inside = x >= f.rect.x && x < f.rect.x + s && y >= f.rect.y && y < f.rect.y + s;
          const bool dark = inside && marker.at<unsigned char>(y - f.rect.y, x - f.rect.x) < 128;
          for (int c = 0; c < nc; ++c)
            image.coverage.at(x, y, c) = dark ? (c == light_c ? 0 : 255) : (c == light_c ? 255 : 0);
        }
    }
  }
  return image;
}

ImageF render_preview(const InkChart& chart, const InkImage& inks) {
  const auto& cov = inks.coverage;
  std::vector<Eigen::Array3d> filters;
  for (const auto& name : inks.channels) filters.push_back(ink_filter(name));
  const Eigen::Array3d base(0.55, 0.55, 0.56), white(0.85, 0.85, 0.85);
  ImageF out(cov.width, cov.height, 3);
  for (int y = 0; y < cov.height; ++y)
    for (int x = 0; x < cov.width; ++x) {
      Eigen::Array3d v = base;
      double w = 0.0;
      for (int c = 0; c < cov.channels; ++c) {
        const double a = cov.at(x, y, c) / 255.0;
        if (inks.channels[c] == chart.options.light_ink)
          w = a;
        else
          v *= (1.0 - a) + a * filters[c];
      }
      v = (1.0 - w) * v + w * white;
      for (int c = 0; c < 3; ++c) out.at(x, y, c) = float(v[c]);
    }
  return out;
}

json chart_manifest(const InkChart& chart) {
  const InkChartOptions& o = chart.options;
  json m;
  m["format"] = kFormat;
  m["version"] = kVersion;
  m["coordinates"] =
      "mm: origin at the bottom-left corner of the image, +x right, +y up, +z out of the chart; "
      "px: image pixels [x, y, width, height], origin top-left, y down";
  json level_values = json::array();
  for (int l = 0; l < o.inks.levels; ++l) level_values.push_back(o.inks.level_value(l));
  m["inks"] = {{"channels", o.inks.channels}, {"levels", o.inks.levels}, {"level_values", level_values}};
  m["tile_px"] = o.tile_px;
  m["inset_px"] = o.inset_px;
  m["dpi"] = o.dpi;
  m["pixel_mm"] = chart.pixel_mm();
  m["grid"] = {{"cols", chart.cols}, {"rows", chart.rows}};
  m["margin_px"] = chart.margin_px;
  m["image_px"] = {chart.width_px, chart.height_px};
  m["size_mm"] = {chart.width_px * chart.pixel_mm(), chart.height_px * chart.pixel_mm()};
  m["randomized"] = o.randomize;
  m["seed"] = o.seed;
  m["controls"] = json::array();
  for (const ControlTile& c : o.controls)
    m["controls"].push_back({{"name", c.name}, {"levels", c.levels}, {"count", c.count}});
  json fid = {{"enabled", o.fiducials},
              {"dictionary", "DICT_4X4_50"},
              {"marker_px", o.marker_px},
              {"light_ink", o.light_ink},
              {"markers", json::array()}};
  for (const Fiducial& f : chart.fiducials) {
    json corners = json::array();
    for (const auto& c : f.corners_mm) corners.push_back({c.x(), c.y()});
    fid["markers"].push_back({{"id", f.id}, {"rect_px", rect_json(f.rect)}, {"corners_mm", corners}});
  }
  m["fiducials"] = fid;
  json tiles = json::array();
  for (const ChartTile& t : chart.tiles) {
    json values = json::array();
    for (int l : t.levels) values.push_back(o.inks.level_value(l));
    json j = {{"index", t.index},
              {"cell", {t.col, t.row}},
              {"kind", t.kind},
              {"levels", t.levels},
              {"values", values},
              {"rect_px", rect_json(t.rect)},
              {"rect_mm", rect_mm_json(chart, t.rect)},
              {"interior_px", rect_json(t.interior)},
              {"interior_mm", rect_mm_json(chart, t.interior)}};
    if (t.kind == "control") j["control"] = t.control;
    tiles.push_back(std::move(j));
  }
  m["tiles"] = std::move(tiles);
  return m;
}

InkChart read_chart_manifest(const fs::path& path) {
  const std::string where = path.string();
  if (!fs::exists(path)) throw Error(where + ": file not found");
  const json m = json_util::parse_file(path);
  json_util::require_format(m, kFormat, kVersion, where);
  InkChartOptions o;
  try {
    const json& inks = json_util::require(m, "inks", where);
    o.inks.channels = json_util::require(inks, "channels", where + ": inks").get<std::vector<std::string>>();
    o.inks.levels = int(json_util::get_integer(inks, "levels", where + ": inks", 2, 256));
    o.tile_px = int(json_util::get_integer(m, "tile_px", where, 2, 4096));
    o.inset_px = int(json_util::get_integer(m, "inset_px", where, 0, 2048));
    o.dpi = json_util::get_number(m, "dpi", where, 1e-6, 100000.0);
    o.randomize = json_util::require(m, "randomized", where).get<bool>();
    o.seed = json_util::require(m, "seed", where).get<std::uint64_t>();
    for (const json& c : json_util::require(m, "controls", where))
      o.controls.push_back({json_util::get_string(c, "name", where + ": controls"),
                            json_util::require(c, "levels", where + ": controls").get<std::vector<int>>(),
                            int(json_util::get_integer(c, "count", where + ": controls", 1, 100000))});
    const json& fid = json_util::require(m, "fiducials", where);
    o.fiducials = json_util::require(fid, "enabled", where + ": fiducials").get<bool>();
    o.marker_px = int(json_util::get_integer(fid, "marker_px", where + ": fiducials", 1, 4096));
    o.light_ink = json_util::get_string(fid, "light_ink", where + ": fiducials");
  } catch (const json::exception& e) {
    throw Error(where + ": malformed field (" + e.what() + ")");
  }
  InkChart chart;
  try {
    chart = layout_ink_chart(o);
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
  // The layout is a deterministic function of the options: the recorded
  // tiles must be exactly those, or the file was edited or damaged.
  const json& tiles = json_util::require(m, "tiles", where);
  if (!tiles.is_array() || tiles.size() != chart.tiles.size())
    throw Error(where + ": lists " + std::to_string(tiles.is_array() ? tiles.size() : 0) + " tiles, its options make " +
                std::to_string(chart.tiles.size()));
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    const ChartTile& t = chart.tiles[k];
    const json& j = tiles[k];
    const bool same = j.value("index", -1) == t.index && j.value("levels", std::vector<int>{}) == t.levels &&
                      j.value("cell", std::vector<int>{}) == std::vector<int>{t.col, t.row} &&
                      j.value("kind", std::string()) == t.kind;
    if (!same)
      throw Error(where + ": tile " + std::to_string(k) + " does not match the layout its options describe (edited?)");
  }
  // So must everything else it records (grid, rectangles in px and mm, the
  // markers): the first field that differs is named.
  if (const json patch = json::diff(chart_manifest(chart), m); !patch.empty())
    throw Error(where + ": field " + patch[0].value("path", std::string("?")) +
                " does not match the layout its options describe (edited?)");
  return chart;
}

void write_ink_chart(const fs::path& dir, const InkChart& chart, bool overwrite) {
  const InkImage inks = render_ink_image(chart);
  const ImageF preview = render_preview(chart, inks);
  write_directory_atomically(dir, overwrite, [&](const fs::path& tmp) {
    write_ink_tiff(tmp / "chart.tif", inks);
    write_png(tmp / "preview.png", preview);
    json_util::write_file(tmp / "chart.json", chart_manifest(chart));
  });
}

}  // namespace biscale::charts
