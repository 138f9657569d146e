// biscale map patch
#include <filesystem>
#include <nlohmann/json.hpp>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/provenance.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/ink_assignment.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace biscale::cli {
namespace {

// Images side by side, separated by a black column.
ImageF side_by_side(const std::vector<ImageF>& images) {
  const int w = images.front().width, h = images.front().height, gap = 4;
  ImageF out(int(images.size()) * (w + gap) - gap, h, 3);
  for (std::size_t k = 0; k < images.size(); ++k)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c) out.at(int(k) * (w + gap) + x, y, c) = images[k].at(x, y, c);
  return out;
}

json patch_json(const mapping::BrdfMappingResult& r, const mapping::InkAssignment& inks,
                const mapping::BrdfMappingOptions& o, const std::string& brdf, const std::string& gamut_path) {
  json facets = json::array();
  for (int f = 0; f < r.patch.field.facet_count(); ++f) {
    const auto& m = inks.facets[std::size_t(f)];
    facets.push_back({{"weights", std::vector<double>(r.patch.weights.row(f).begin(), r.patch.weights.row(f).end())},
                      {"ink", std::vector<int>(m.ink.begin(), m.ink.end())},
                      {"ink_weights", std::vector<double>(m.weights.begin(), m.weights.end())},
                      {"ink_error", m.error}});
  }
  return {
      {"format", "biscale-patch"},
      {"version", 1},
      {"geometry",
       {{"n_h", o.geometry.n_h},
        {"pitch_mm", o.geometry.pitch_mm},
        {"diagonal", "(i,j)-(i+1,j+1)"},
        {"heights_mm", r.patch.field.heights()}}},
      {"facets", facets},
      {"error",
       {{"initial_fit", r.initial_error},
        {"fit", r.fit_error},
        {"mapped", inks.error_before},
        {"printed", inks.error_after},
        {"grid", std::to_string(o.error_grid.n_theta) + "x" + std::to_string(o.error_grid.n_phi)}}},
      {"optimization",
       {{"rounds", r.rounds},
        {"stop", to_string(r.stop)},
        {"round_errors", r.round_errors},
        {"step_phi", o.step_phi},
        {"seed", o.seed}}},
      {"limits", {{"max_height_range_mm", o.limits.max_height_range_mm}, {"max_slope_rad", o.limits.max_slope_rad}}},
      {"provenance",
       {{"brdf", brdf}, {"gamut", gamut_path}, {"date", utc_timestamp()}, {"software", "biscale " BISCALE_VERSION}}}};
}

void add_patch(CLI::App& parent, const GlobalOptions& g) {
  struct Args {
    std::string brdf, gamut, out, view = "0,0";
    mapping::BrdfMappingOptions options;
    double max_slope_deg = 70.0;
    int slice_size = 128;
    bool overwrite = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = parent.add_subcommand(
      "patch", "map one BRDF to one bi-scale patch: heights, facet inks, error and slices (paper Sec. 4.1, Fig. 9)");
  cmd->add_option("--brdf", a->brdf, "the input BRDF: inline JSON, a .json spec, RGL .bsdf, MERL .binary or .exr")
      ->required();
  cmd->add_option("--gamut", a->gamut, "gamut file from 'biscale gamut build'")->required();
  cmd->add_option("--out", a->out, "output directory (patch.json, slices.png, slices.exr)")->required();
  cmd->add_option("--nh", a->options.geometry.n_h, "cells per patch side N_h (default 5)")->check(CLI::Range(2, 16));
  cmd->add_option("--pitch", a->options.geometry.pitch_mm, "grid pitch in mm (default 0.14)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-height-range", a->options.limits.max_height_range_mm,
                  "highest minus lowest vertex, mm (default 0.5)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-slope", a->max_slope_deg, "steepest facet, degrees (default 70)")
      ->check(CLI::Range(1.0, 89.0));
  cmd->add_option("--step-phi", a->options.step_phi,
                  "error-grid directions per theta row that each height step draws (default 8)")
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--rounds", a->options.max_rounds, "most rounds of the alternation (default 16)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--min-reduction", a->options.min_reduction,
                  "stop when 3 rounds in a row lower the error by less than this fraction (default 0.01)")
      ->check(CLI::Range(0.0, 0.99));
  cmd->add_option("--view", a->view, "view direction THETA,PHI of the slices, degrees (default 0,0: top view)");
  cmd->add_option("--slice-size", a->slice_size, "slice images' size in pixels (default 128)")
      ->check(CLI::Range(16, 2048));
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output directory");
  cmd->callback([a, &g] {
    const fs::path out(a->out);
    if (fs::exists(out) && !a->overwrite) throw Error(a->out + ": already exists; pass --overwrite to replace it");
    a->options.limits.max_slope_rad = a->max_slope_deg * kPi / 180.0;
    a->options.seed = g.seed;
    a->options.validate();
    const Vec3 wo = parse_direction(a->view, true, "--view");
    const Brdf brdf = load_brdf(a->brdf);
    const gamut::Gamut gamut = gamut::read_gamut(a->gamut);
    const auto& basis = gamut.data().basis;
    const mapping::MappingDomains domains(a->options);
    const mapping::MappingTarget target = mapping::sample_target(brdf, domains);

    ProgressBar bar(g, "BRDF mapping");
    a->options.on_round = [&](int round, int rounds) { bar.update(std::size_t(round), std::size_t(rounds)); };
    const mapping::BrdfMappingResult r = mapping::map_brdf(target, basis, a->options, domains);
    bar.finish();
    const mapping::InkAssignment inks =
        mapping::assign_inks(r.patch, gamut, target.error, domains.error, a->options.error_subdivisions);

    // Slices have many light directions: 8 x 8 subdivisions (64 visibility
    // points per facet) suffice for a picture.
    const int size = a->slice_size;
    const ImageF want = render_slice([&](const Vec3& wi, const Vec3& o) { return brdf.eval_cosine(wi, o); }, wo, size);
    std::vector<ImageF> images = {want};
    for (ImageF& i : mapping::render_patch_slices(r.patch.field, basis,
                                                  std::vector{r.patch.weights, inks.printed.weights}, wo, size, 8))
      images.push_back(std::move(i));
    const ImageF slices = side_by_side(images);
    const json doc = patch_json(r, inks, a->options, a->brdf, a->gamut);
    write_directory_atomically(out, a->overwrite, [&](const fs::path& dir) {
      write_text_atomically(dir / "patch.json", doc.dump(2) + "\n");
      write_exr(dir / "slices.exr", slices, {"R", "G", "B"},
                {{"biscale.content", "rho cos(theta_i) slices: target | mapped | printed"}});
      write_png(dir / "slices.png", slices, auto_exposure(want));
    });
    char line[256];
    std::snprintf(line, sizeof line, "error (%dx%d x %dx%d): mapped %.2f%%, printed %.2f%% (fit %.2f%%, %d rounds, %s)",
                  a->options.error_grid.n_theta, a->options.error_grid.n_phi, a->options.error_grid.n_theta,
                  a->options.error_grid.n_phi, 100 * inks.error_before, 100 * inks.error_after, 100 * r.fit_error,
                  r.rounds, to_string(r.stop).c_str());
    std::printf("%s\n", line);
    info(g, "wrote " + (out / "patch.json").string() + " and " + (out / "slices.png").string() +
                " (target | mapped | printed)");
  });
}

}  // namespace

void add_map_commands(CLI::App& app, const GlobalOptions& g) {
  CLI::App* map = app.add_subcommand("map", "bi-scale mapping: input BRDFs to printable patches");
  map->require_subcommand(1);
  add_patch(*map, g);
}

}  // namespace biscale::cli
