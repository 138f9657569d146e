// biscale chart ink | chart vernier, and biscale register
#include <cstdio>
#include <filesystem>

#include "biscale/charts/ink_chart.hpp"
#include "biscale/charts/vernier.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace biscale::cli {
namespace {

using namespace biscale::charts;

// "NAME:L1,L2,...[:COUNT]"
ControlTile parse_control(const std::string& text, const InkSet& inks) {
  const std::size_t a = text.find(':');
  if (a == std::string::npos || a == 0)
    throw UsageError("--control: expected NAME:LEVELS[:COUNT] (e.g. base:0,0,0,0:8), got '" + text + "'");
  const std::size_t b = text.find(':', a + 1);
  const std::string levels = text.substr(a + 1, b == std::string::npos ? std::string::npos : b - a - 1);
  ControlTile c;
  c.name = text.substr(0, a);
  for (double v : parse_numbers(levels, inks.channels.size(), "--control " + c.name)) {
    if (v != std::floor(v)) throw UsageError("--control " + c.name + ": levels are integers");
    c.levels.push_back(int(v));
  }
  if (b != std::string::npos) {
    const double n = parse_numbers(text.substr(b + 1), 1, "--control " + c.name + " (count)")[0];
    if (n != std::floor(n) || n < 1) throw UsageError("--control " + c.name + ": the count must be a positive integer");
    c.count = int(n);
  }
  return c;
}

void add_ink(CLI::App& chart, const GlobalOptions& g) {
  struct Args {
    std::string inks = "R,G,B,W", out;
    int levels = 8;
    std::vector<std::string> controls;
    bool no_fiducials = false, overwrite = false;
    InkChartOptions options;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = chart.add_subcommand("ink", "the ink-combination chart: printer TIFF, preview PNG, chart.json");
  cmd->add_option("--inks", a->inks, "ink channels, comma-separated");
  cmd->add_option("--levels", a->levels, "levels per channel (8: 8^4 = 4096 tiles)");
  cmd->add_option("--tile-px", a->options.tile_px, "tile side in printer pixels");
  cmd->add_option("--inset-px", a->options.inset_px, "measurement interior inset from tile edges");
  cmd->add_option("--dpi", a->options.dpi, "printing resolution (325.12: 1280 px = 100 mm)");
  cmd->add_flag("--randomize", a->options.randomize, "shuffle the tiles (with --seed)");
  cmd->add_option("--control", a->controls, "NAME:LEVELS[:COUNT] control tiles, repeatable (e.g. base:0,0,0,0:8)")
      ->take_all();
  cmd->add_flag("--no-fiducials", a->no_fiducials, "no ArUco markers and margin");
  cmd->add_option("--marker-px", a->options.marker_px, "ArUco marker side in pixels");
  cmd->add_option("--out", a->out, "output directory")->required();
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output directory");
  cmd->callback([a, &g] {
    as_usage([&] { a->options.inks = InkSet::parse(a->inks, a->levels); });
    a->options.seed = g.seed;
    a->options.fiducials = !a->no_fiducials;
    for (const auto& c : a->controls) a->options.controls.push_back(parse_control(c, a->options.inks));
    as_usage([&] { a->options.validate(); });
    const InkChart chart = layout_ink_chart(a->options);
    write_ink_chart(a->out, chart, a->overwrite);
    char line[256];
    std::snprintf(line, sizeof line, "wrote %s: %zu tiles (%d x %d), %d x %d px, %.1f x %.1f mm, %zu fiducials",
                  a->out.c_str(), chart.tiles.size(), chart.cols, chart.rows, chart.width_px, chart.height_px,
                  chart.width_px * chart.pixel_mm(), chart.height_px * chart.pixel_mm(), chart.fiducials.size());
    info(g, line);
  });
}

void add_vernier(CLI::App& chart, const GlobalOptions& g) {
  struct Args {
    std::string inks = "R,G,B,W", light = "W", out;
    bool overwrite = false;
    VernierOptions options;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = chart.add_subcommand("vernier", "Vernier registration scales: geometry data and colour-scale images");
  cmd->add_option("--marks", a->options.marks, "marks -N..N on each scale");
  cmd->add_option("--dpi", a->options.dpi, "UV printer resolution");
  cmd->add_option("--colour-interval-px", a->options.colour_interval_px, "colour scale interval");
  cmd->add_option("--bar-px", a->options.bar_width_px, "bar width in pixels");
  cmd->add_option("--ridge-mm", a->options.ridge_height_mm, "relief of the geometry bars, mm");
  cmd->add_option("--inks", a->inks, "ink channels of the colour scale images");
  cmd->add_option("--light-ink", a->light, "the ink left off the bars");
  cmd->add_option("--out", a->out, "output directory")->required();
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output directory");
  cmd->callback([a, &g] {
    a->options.geometry_interval_px = a->options.colour_interval_px + 1;
    as_usage([&] { a->options.validate(); });
    InkSet inks;
    as_usage([&] { inks = InkSet::parse(a->inks, 2); });
    write_directory_atomically(a->out, a->overwrite, [&](const fs::path& tmp) {
      json_util::write_file(tmp / "vernier_geometry.json", vernier_geometry(a->options));
      for (bool along_x : {true, false}) {
        const InkImage image = vernier_colour_image(a->options, inks.channels, a->light, along_x);
        const std::string name = along_x ? "vernier_x" : "vernier_y";
        write_ink_tiff(tmp / (name + ".tif"), image);
        ImageF preview(image.coverage.width, image.coverage.height, 1, 1.0f);
        for (std::size_t k = 0; k < preview.data.size(); ++k)
          if (image.coverage.data[k * image.channels.size()] || image.channels.size() == 1) preview.data[k] = 0.0f;
        write_png(tmp / (name + ".png"), preview);
      }
    });
    info(g, "wrote " + a->out + ": vernier_geometry.json, vernier_x.tif/.png, vernier_y.tif/.png");
  });
}

void add_register(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::string ink, out, inks;
    int mark_x = 0, mark_y = 0;
    bool overwrite = false;
    VernierOptions options;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "register", "shift an ink image by the Vernier marks read on the printed block (paper Sec. 5)");
  cmd->add_option("--ink", a->ink, "ink image to print (TIFF)")->required();
  cmd->add_option("--x-mark", a->mark_x, "number of the aligned mark on the x scale")->required();
  cmd->add_option("--y-mark", a->mark_y, "number of the aligned mark on the y scale")->required();
  cmd->add_option("--marks", a->options.marks, "the scales' mark range -N..N");
  cmd->add_option("--inks", a->inks, "expected ink channels, comma-separated (checked against the image)");
  cmd->add_option("--out", a->out, "output ink image (TIFF)")->required();
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output file");
  cmd->callback([a, &g] {
    if (fs::exists(a->out) && !a->overwrite)
      throw Error(a->out + ": already exists; choose another output or pass --overwrite");
    const Eigen::Vector2i shift = registration_shift(a->mark_x, a->mark_y, a->options);
    const InkImage image = read_ink_tiff(a->ink);
    if (!a->inks.empty()) require_channels(image, InkSet::parse(a->inks, 2).channels, a->ink);
    write_ink_tiff(a->out, shift_ink_image(image, shift.x(), shift.y()));
    char line[256];
    std::snprintf(line, sizeof line, "shifted by (%d, %d) px = (%.4f, %.4f) mm; wrote %s", shift.x(), shift.y(),
                  shift.x() * image.pixel_pitch_mm(), shift.y() * image.pixel_pitch_mm(), a->out.c_str());
    info(g, line);
  });
}

}  // namespace

void add_chart_commands(CLI::App& app, const GlobalOptions& g) {
  CLI::App* chart = app.add_subcommand("chart", "printable charts: ink combinations, registration scales");
  chart->require_subcommand(1);
  add_ink(*chart, g);
  add_vernier(*chart, g);
  add_register(app, g);
}

}  // namespace biscale::cli
