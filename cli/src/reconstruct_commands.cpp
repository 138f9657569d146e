// biscale reconstruct
#include <algorithm>
#include <filesystem>

#include "biscale/capture/session.hpp"
#include "biscale/core/error.hpp"
#include "biscale/reconstruct/reconstruct.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace biscale::cli {

void add_reconstruct_commands(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::string session, chart, out;
    std::string f0 = "per-tile";
    double scale = 0.0;
    int max_pixels = 8, f0_tiles = reconstruct::ReconstructOptions().f0_tiles;
    bool overwrite = false, per_pixel = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("reconstruct", "fit every ink combination's BRDF from a capture session");
  cmd->add_option("--session", a->session, "capture session folder")->required();
  cmd->add_option("--chart", a->chart, "chart.json of the captured chart")->required();
  cmd->add_option("--out", a->out, "output folder (measurements.json, contact_sheet.png)")->required();
  cmd->add_option("--f0", a->f0,
                  "Schlick's f0: a value 0..1 to hold (the base coat's), 'shared' (one for the chart, fitted "
                  "jointly; a view far from grazing barely determines it) or 'per-tile' (each tile its own)");
  cmd->add_option("--f0-tiles", a->f0_tiles, "tiles that --f0 shared is fitted on")->check(CLI::Range(1, 100000));
  cmd->add_option("--radiometric-scale", a->scale,
                  "frame value per unit radiance and second (default for virtual sessions: the lab's sensitivity)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-pixels", a->max_pixels, "pixels per tile in the fit")->check(CLI::Range(1, 4096));
  cmd->add_flag("--per-pixel", a->per_pixel,
                "also fit each used pixel on its own and write the parameter maps (pixel_fits.exr)");
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output folder");
  cmd->callback([a, &g] {
    const fs::path session(a->session);
    const capture::Session recorded = capture::read_session(session);
    reconstruct::ReconstructOptions options;
    options.fit.max_pixels = a->max_pixels;
    options.per_pixel = a->per_pixel;
    options.f0_tiles = a->f0_tiles;
    if (a->f0 == "shared") {
      options.shared_f0 = true;
    } else if (a->f0 != "per-tile") {
      std::vector<double> v;
      try {
        v = parse_numbers(a->f0, 1, "--f0");
      } catch (const UsageError&) {
      }
      if (v.empty() || !(v[0] >= 0.0 && v[0] <= 1.0))
        throw UsageError("--f0: must be a value 0..1, 'shared' or 'per-tile', not " + a->f0);
      options.fit.fixed_f0 = v[0];
    }
    if (a->scale > 0.0) {
      options.fit.radiometric_scale = a->scale;
    } else if (recorded.camera_id == "virtual" && recorded.rig.virtual_lab.contains("sensitivity") &&
               recorded.rig.virtual_lab["sensitivity"].is_number()) {
      options.fit.radiometric_scale = recorded.rig.virtual_lab["sensitivity"].get<double>();
    } else {
      throw UsageError("--radiometric-scale: required for sessions of a real camera (a radiometric calibration)");
    }
    const charts::InkChart chart = charts::read_chart_manifest(a->chart);
    ProgressBar bar(g, "fit");
    options.progress = [&](std::size_t done, std::size_t total) { bar.update(done, total); };
    const reconstruct::Measurements m = reconstruct::reconstruct_session(session, chart, a->chart, options);
    bar.finish();
    reconstruct::write_measurements(a->out, m, chart, a->overwrite);
    std::size_t flagged = 0;
    std::vector<double> residuals;
    for (const auto& t : m.tiles) flagged += !t.fit.flags.empty(), residuals.push_back(t.fit.rms_residual);
    std::sort(residuals.begin(), residuals.end());
    char line[512];
    char f0[160] = "f0 per tile";
    if (m.shared_f0)
      std::snprintf(f0, sizeof f0, "f0 %.3f (fitted jointly on %d tiles; every f0 from %.3f to %.3f fits within 1%%)",
                    m.shared_f0->f0, m.shared_f0->tiles, m.shared_f0->low, m.shared_f0->high);
    else if (options.fit.fixed_f0)
      std::snprintf(f0, sizeof f0, "f0 %.3f (given)", *options.fit.fixed_f0);
    std::snprintf(line, sizeof line,
                  "wrote %s: %zu tiles, %zu flagged, median trace residual %.2f%%; %s; registration rms %.2f px; "
                  "%.1f s registering, %.1f s reading, %.1f s fitting f0, %.1f s fitting",
                  a->out.c_str(), m.tiles.size(), flagged, 100 * residuals[residuals.size() / 2], f0,
                  m.pose.reprojection_rms_px, m.times.registration, m.times.reading, m.times.f0, m.times.fitting);
    info(g, line);
  });
}

}  // namespace biscale::cli
