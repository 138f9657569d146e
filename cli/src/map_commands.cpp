// biscale map (stages 1 to 3 of an SVBRDF) and biscale map patch (one BRDF)
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <tuple>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/provenance.hpp"
#include "biscale/core/rotated_brdf.hpp"
#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/ink_assignment.hpp"
#include "biscale/mapping/patches_file.hpp"
#include "biscale/mapping/run_manifest.hpp"
#include "biscale/mapping/shading_frame_mapping.hpp"
#include "biscale/mapping/svbrdf_mapping.hpp"
#include "biscale/mapping/whole_surface.hpp"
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

// `unrotated`: stage 1's result when the patch was mapped in a shading frame
// (stage 2, `r`), else null.
json patch_json(const mapping::BrdfMappingResult& r, const mapping::InkAssignment& inks,
                const mapping::BrdfMappingOptions& options, const std::string& brdf, const std::string& gamut_path,
                const ShadingFrame& frame, const mapping::BrdfMappingResult* unrotated) {
  json facets = json::array();
  for (int f = 0; f < r.patch.field.facet_count(); ++f) {
    const auto& m = inks.facets[std::size_t(f)];
    facets.push_back({{"weights", std::vector<double>(r.patch.weights.row(f).begin(), r.patch.weights.row(f).end())},
                      {"ink", std::vector<int>(m.ink.begin(), m.ink.end())},
                      {"ink_weights", std::vector<double>(m.weights.begin(), m.weights.end())},
                      {"ink_error", m.error}});
  }
  const auto vec = [](const Vec3& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
  const mapping::Ramp ramp = r.patch.field.ramp();
  std::vector<int> diagonals;
  for (mapping::Diagonal d : r.patch.field.diagonals()) diagonals.push_back(int(d));
  json doc = {
      {"format", "biscale-patch"},
      {"version", 2},
      {"geometry",
       {{"n_h", options.geometry.n_h},
        {"pitch_mm", options.geometry.pitch_mm},
        {"diagonals", diagonals},
        {"heights_mm", r.patch.field.heights()},
        {"ramp_mm", {ramp.x_mm, ramp.y_mm}}}},
      {"frame", {{"normal", vec(frame.normal())}, {"tangent", vec(frame.tangent())}}},
      {"facets", facets},
      {"error",
       {{"initial_fit", r.initial_error},
        {"fit", r.fit_error},
        {"mapped", inks.error_before},
        {"printed", inks.error_after},
        {"grid", std::to_string(options.error_grid.n_theta) + "x" + std::to_string(options.error_grid.n_phi)}}},
      {"optimization",
       {{"rounds", r.rounds},
        {"stop", to_string(r.stop)},
        {"round_errors", r.round_errors},
        {"step_phi", options.step_phi},
        {"patience", unrotated ? options.frame_patience : options.patience},
        {"max_rounds", unrotated ? options.frame_rounds : options.max_rounds},
        {"diagonal_passes", unrotated ? options.frame_diagonal_passes : options.diagonal_passes},
        {"starts", r.starts},
        {"seed", r.seed}}},
      {"limits",
       {{"max_height_range_mm", options.limits.max_height_range_mm}, {"max_slope_rad", options.limits.max_slope_rad}}},
      {"provenance",
       {{"brdf", brdf}, {"gamut", gamut_path}, {"date", utc_timestamp()}, {"software", "biscale " BISCALE_VERSION}}}};
  if (unrotated) doc["error"]["unrotated"] = {{"mapped", unrotated->error}, {"rounds", unrotated->rounds}};
  return doc;
}

// The options of the alternation from a stage-1 patch turned into its
// frame, for `map patch` and `map` alike; `turned` says which patch that is.
void add_turned_start_options(CLI::App& cmd, mapping::BrdfMappingOptions& o, const std::string& turned) {
  const auto option = [&](const char* name, auto& value, const std::string& help, auto lowest, auto highest) {
    cmd.add_option(name, value, turned + ": " + help)->check(CLI::Range(lowest, highest))->capture_default_str();
  };
  option("--frame-patience", o.frame_patience, "stalled rounds in a row that stop it", 1, 1000);
  option("--frame-rounds", o.frame_rounds, "most rounds", 1, 1000);
  option("--frame-diagonal-passes", o.frame_diagonal_passes,
         "passes in which each cell tries its other diagonal when the rounds would stop (0: the paper's fixed split)",
         0, 100);
  option("--frame-starts", o.frame_starts, "most alternations, each with the next seed", 1, 100);
  option("--frame-restart-ratio", o.frame_restart_ratio,
         "another alternation while the best error exceeds this multiple of the unrotated (stage-1) error", 1.0, 1e6);
}

void add_patch(CLI::App& parent, const GlobalOptions& g) {
  struct Args {
    std::string brdf, gamut, out, view = "0,0", normal = "0,0", tangent = "90,0";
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
  cmd->add_option("--nh", a->options.geometry.n_h, "cells per patch side N_h")->check(CLI::Range(2, 16));
  cmd->add_option("--pitch", a->options.geometry.pitch_mm, "grid pitch in mm")->check(CLI::PositiveNumber);
  cmd->add_option("--max-height-range", a->options.limits.max_height_range_mm, "highest minus lowest vertex, mm")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-slope", a->max_slope_deg, "steepest facet, degrees")->check(CLI::Range(1.0, 89.0));
  cmd->add_option("--step-phi", a->options.step_phi, "error-grid directions per theta row that each height step draws")
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--rounds", a->options.max_rounds, "most rounds of the alternation")->check(CLI::Range(1, 1000));
  cmd->add_option("--min-reduction", a->options.min_reduction,
                  "a round that lowers the error by less than this fraction stalls")
      ->check(CLI::Range(0.0, 0.99));
  cmd->add_option("--patience", a->options.patience, "stop after this many stalled rounds in a row")
      ->check(CLI::Range(1, 1000));
  add_turned_start_options(*cmd, a->options, "the patch turned into the frame (with --normal or --tangent)");
  cmd->add_option("--weights-tolerance", a->options.weights_tolerance,
                  "a weights step stops when an iteration lowers its objective by less than this fraction")
      ->check(CLI::Range(1e-15, 1e-3));
  cmd->add_option("--normal", a->normal,
                  "shading normal THETA,PHI, degrees (0,0: +Z); a tilted frame adds shading-frame mapping "
                  "(paper Sec. 4.2)");
  cmd->add_option("--tangent", a->tangent,
                  "shading tangent THETA,PHI, degrees, projected onto the plane normal to --normal (90,0: +X); an "
                  "isotropic BRDF, whose tangent is free, takes the frame that turns its patch least");
  cmd->add_option("--view", a->view, "view direction THETA,PHI of the slices, degrees (0,0: top view)");
  cmd->add_option("--slice-size", a->slice_size, "slice images' size in pixels")->check(CLI::Range(16, 2048));
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output directory");
  cmd->callback([a, &g] {
    const fs::path out(a->out);
    if (fs::exists(out) && !a->overwrite) throw Error(a->out + ": already exists; pass --overwrite to replace it");
    a->options.limits.max_slope_rad = a->max_slope_deg * kPi / 180.0;
    a->options.seed = g.seed;
    as_usage([&] { a->options.validate(); });
    const Vec3 wo = parse_direction(a->view, true, "--view");
    const Vec3 normal = parse_direction(a->normal, true, "--normal");
    const Vec3 tangent = parse_direction(a->tangent, true, "--tangent");
    if (std::acos(std::clamp(normal.z(), -1.0, 1.0)) > a->options.limits.max_slope_rad)
      throw UsageError("--normal: the normal " + a->normal + " is tilted more than --max-slope (" +
                       std::to_string(a->max_slope_deg) + " degrees): no patch that the printer can build has it");
    if (normal.cross(tangent).norm() < 1e-3)
      throw UsageError("--tangent: " + a->tangent + " is parallel to --normal " + a->normal);
    const Brdf brdf = load_brdf(a->brdf);
    // An isotropic BRDF's tangent is free: its patch takes the frame that turns it least.
    const ShadingFrame frame =
        brdf.isotropic() ? mapping::least_turned_frame(normal) : ShadingFrame::from_normal_tangent(normal, tangent);
    const bool framed = (frame.local_to_world() - ShadingFrame().local_to_world()).norm() > 1e-12;
    const gamut::Gamut gamut = gamut::read_gamut(a->gamut);
    const auto& basis = gamut.data().basis;
    const mapping::MappingDomains domains(a->options);
    const mapping::MappingTarget target = mapping::sample_target(brdf, domains);

    std::optional<ProgressBar> bar(std::in_place, g, "BRDF mapping");
    a->options.on_round = [&](int round, int rounds) { bar->update(std::size_t(round), std::size_t(rounds)); };
    const mapping::BrdfMappingResult unrotated = mapping::map_brdf(target, basis, a->options, domains);
    bar->finish();
    // In a frame, stage 2 maps the rotated BRDF (Eq. 9) from the rotated patch.
    const RotatedBrdf rotated(brdf, frame);
    const mapping::MappingTarget rotated_target =
        framed ? mapping::sample_target(rotated, domains) : mapping::MappingTarget{};
    std::optional<mapping::BrdfMappingResult> in_frame;
    if (framed) {
      bar.emplace(g, "shading-frame mapping");
      in_frame = mapping::map_shading_frame(unrotated.patch, unrotated.error, frame, rotated_target, basis, a->options,
                                            domains);
      bar->finish();
    }
    const mapping::BrdfMappingResult& r = framed ? *in_frame : unrotated;
    const BrdfSamples& want_error = framed ? rotated_target.error : target.error;
    const mapping::InkAssignment inks =
        mapping::assign_inks(r.patch, gamut, want_error, domains.error, a->options.error_subdivisions);

    // Slices have many light directions: 8 x 8 subdivisions (64 visibility
    // points per facet) suffice for a picture.
    const int size = a->slice_size;
    const ImageF want = render_slice(
        [&](const Vec3& wi, const Vec3& o) { return framed ? rotated.eval_cosine(wi, o) : brdf.eval_cosine(wi, o); },
        wo, size);
    std::vector<ImageF> images = {want};
    for (ImageF& i : mapping::render_patch_slices(r.patch.field, basis,
                                                  std::vector{r.patch.weights, inks.printed.weights}, wo, size, 8))
      images.push_back(std::move(i));
    const ImageF slices = side_by_side(images);
    const json doc = patch_json(r, inks, a->options, a->brdf, a->gamut, frame, framed ? &unrotated : nullptr);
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
    if (framed)
      std::printf("unrotated BRDF (stage 1): mapped %.2f%% (%d rounds); in its frame (stage 2):\n",
                  100 * unrotated.error, unrotated.rounds);
    std::printf("%s\n", line);
    info(g, "wrote " + (out / "patch.json").string() + " and " + (out / "slices.png").string() +
                " (target | mapped | printed)");
  });
}

// CRC-32 of the files that make an input: a RUN folder remembers its inputs by them.
std::string fingerprint(const fs::path& path) {
  std::vector<fs::path> files;
  if (fs::is_directory(path)) {
    for (const auto& e : fs::recursive_directory_iterator(path))
      if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
  } else {
    files.push_back(path);
  }
  uLong crc = crc32(0L, Z_NULL, 0);
  for (const fs::path& f : files) {
    const std::string name = fs::relative(f, fs::is_directory(path) ? path : path.parent_path()).string();
    const std::string bytes = read_text_file(f);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(name.data()), uInt(name.size()));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size()));
  }
  char hex[16];
  std::snprintf(hex, sizeof hex, "%08lx", crc);
  return std::string("crc32:") + hex;
}

std::size_t physical_memory() {
  const long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGE_SIZE);
  return pages > 0 && size > 0 ? std::size_t(pages) * std::size_t(size) : std::size_t(4) << 30;
}

// Every option that changes the result; a resumed run must have the same.
json options_json(const mapping::SvbrdfMappingOptions& options, const mapping::WholeSurfaceOptions& surface) {
  const auto& b = options.brdf;
  return {{"n_h", b.geometry.n_h},
          {"pitch_mm", b.geometry.pitch_mm},
          {"max_height_range_mm", b.limits.max_height_range_mm},
          {"max_slope_rad", b.limits.max_slope_rad},
          {"init_grid", {b.init_grid.n_theta, b.init_grid.n_phi}},
          {"error_grid", {b.error_grid.n_theta, b.error_grid.n_phi}},
          {"step_phi", b.step_phi},
          {"seed", b.seed},
          {"fit_subdivisions", b.fit_subdivisions},
          {"error_subdivisions", b.error_subdivisions},
          {"min_reduction", b.min_reduction},
          {"rounds", b.max_rounds},
          {"patience", b.patience},
          {"frame_patience", b.frame_patience},
          {"frame_rounds", b.frame_rounds},
          {"frame_diagonal_passes", b.frame_diagonal_passes},
          {"frame_starts", b.frame_starts},
          {"frame_restart_ratio", b.frame_restart_ratio},
          {"height_iterations", b.height_iterations},
          {"weights_tolerance", b.weights_tolerance},
          {"shape_tolerance", options.shape_tolerance},
          {"shape_grid", {options.shape_grid.n_theta, options.shape_grid.n_phi}},
          {"height_margin", std::isfinite(options.height_margin) ? json(options.height_margin) : json("inf")},
          {"height_probes", options.height_probes},
          {"member_rounds", options.member_rounds},
          {"refit_tolerance", options.refit_tolerance},
          {"refit_admm_iterations", options.refit_admm_iterations},
          {"ink_candidates", options.printable.candidates},
          {"ink_sweeps", options.printable.max_sweeps},
          {"ink_tolerance", options.printable.tolerance},
          {"block_pixels", options.block_pixels},
          {"neighbours", surface.neighbours},
          {"sweeps", surface.max_sweeps},
          {"sweep_threshold", surface.sweep_threshold}};
}

// What the sweeps did, for the summary line.
std::string sweeps_text(const std::vector<double>& sweeps) {
  if (sweeps.empty()) return "no sweeps";
  char text[160];
  std::snprintf(text, sizeof text, "%zu sweep%s kept (their directions: mean %.2f%% to %.2f%%)", sweeps.size() - 1,
                sweeps.size() == 2 ? "" : "s", 100 * sweeps.front(), 100 * sweeps.back());
  return text;
}

// A heat-map scale that reads well: the 99th percentile rounded up to 1, 2 or 5 in its decade.
double nice_scale(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const double v = values.empty() ? 0.0 : values[std::size_t(0.99 * double(values.size() - 1))];
  if (!(v > 0.0)) return 0.01;
  const double decade = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (v <= m * decade) return m * decade;
  return 10.0 * decade;
}

// What every finished stage records; each adds its own fields.
mapping::RunStage finished_stage(std::size_t pixels, const mapping::ErrorDistribution& mapped,
                                 const mapping::ErrorDistribution& printed, double seconds) {
  mapping::RunStage record;
  record.pixels = pixels;
  record.error_mapped = mapped;
  record.error_printed = printed;
  record.seconds = seconds;
  record.finished = utc_timestamp();
  return record;
}

// Whether the run records stage `s` (1-based) and all before it as done,
// with their patches files in place.
bool stage_done(const mapping::RunManifest& run, const fs::path& out, int s) {
  for (int k = 1; k <= s; ++k)
    if (!run.stages.contains(mapping::kRunStageNames[std::size_t(k - 1)]) ||
        !fs::exists(out / ("stage" + std::to_string(k)) / "patches.bin"))
      return false;
  return true;
}

// A stage's folder: its patches file and error maps (EXR, PNG with a colour
// bar), `before` (errors before the stage) too where given, and what `extra`
// writes; returns the distributions of mapped and printed errors.
std::pair<mapping::ErrorDistribution, mapping::ErrorDistribution> write_stage(
    const fs::path& stage_dir, const mapping::PatchesFile& patches, const mapping::SvbrdfMappingOptions& options,
    int stage, const std::vector<double>* before = nullptr, const std::function<void(const fs::path&)>& extra = {}) {
  const int w = patches.width, h = patches.height;
  std::vector<std::pair<std::string, const std::vector<double>*>> maps{{"mapped", &patches.mapped_error},
                                                                       {"printed", &patches.printed_error}};
  if (before) maps.insert(maps.begin(), {"before", before});
  ImageF errors(w, h, int(maps.size()));
  std::vector<std::string> names;
  std::vector<double> all;
  for (std::size_t c = 0; c < maps.size(); ++c) {
    names.push_back(maps[c].first);
    all.insert(all.end(), maps[c].second->begin(), maps[c].second->end());
    for (std::size_t p = 0; p < patches.pixel_count(); ++p)
      errors.at(int(p % std::size_t(w)), int(p / std::size_t(w)), int(c)) = float((*maps[c].second)[p]);
  }
  const double scale = 100.0 * nice_scale(all);
  write_directory_atomically(stage_dir, true, [&](const fs::path& dir) {
    mapping::write_patches(dir / "patches.bin", patches);
    write_exr(dir / "errors.exr", errors, names,
              {{"biscale.content", "per-pixel core relative error (fraction) of stage " + std::to_string(stage) +
                                       ", on the " + std::to_string(options.brdf.error_grid.n_theta) + "x" +
                                       std::to_string(options.brdf.error_grid.n_phi) + " grid squared"}});
    for (std::size_t c = 0; c < maps.size(); ++c) {
      ImageF percent(w, h, 1);
      for (std::size_t p = 0; p < patches.pixel_count(); ++p) percent.data[p] = 100.0f * float((*maps[c].second)[p]);
      write_heat_map_png(dir / ("error_" + maps[c].first + ".png"), percent, scale, "%.1f%%");
    }
    if (extra) extra(dir);
  });
  return {mapping::error_distribution(patches.mapped_error), mapping::error_distribution(patches.printed_error)};
}

// Pixels whose BRDF the gamut cannot come near (a mirror, a lobe sharper or
// brighter than every ink's): mapping only gets as close as the inks and
// heights allow, so a user is told, not left to find it in the error maps.
void warn_out_of_reach(const std::string& stage, const mapping::PatchesFile& patches, const fs::path& stage_dir) {
  constexpr double kFarOutside = 0.5;  // mapped error, a fraction
  const std::vector<double>& e = patches.mapped_error;
  if (e.empty()) return;
  std::size_t count = 0;
  for (double x : e) count += x >= kFarOutside ? 1 : 0;
  if (count == 0) return;
  const std::size_t worst = std::size_t(std::max_element(e.begin(), e.end()) - e.begin());
  char line[512];
  std::snprintf(line, sizeof line,
                "%s: %zu of %zu pixels map with an error of %.0f%% or more (the worst: pixel (%zu, %zu), %.1f%%); "
                "their BRDFs lie far outside what this gamut's inks and heights reproduce (a near-mirror, or a lobe "
                "sharper or brighter than every ink's); see %s",
                stage.c_str(), count, e.size(), 100 * kFarOutside, worst % std::size_t(patches.width),
                worst / std::size_t(patches.width), 100 * e[worst], (stage_dir / "error_mapped.png").string().c_str());
  warn(line);
}

void add_map_svbrdf(CLI::App& map, const GlobalOptions& g) {
  struct Args {
    std::string svbrdf, gamut, out;
    mapping::SvbrdfMappingOptions options;
    double max_slope_deg = 70.0, memory_limit_gib = 0.0;
    int stages = 3;
    mapping::WholeSurfaceOptions surface;  // neighbours and sweeps; the rest from `options`
    bool resume = false, overwrite = false;
  };
  auto a = std::make_shared<Args>();
  map.add_option("--svbrdf", a->svbrdf, "input SVBRDF folder (svbrdf.json and its maps)");
  map.add_option("--gamut", a->gamut, "gamut file from 'biscale gamut build'");
  map.add_option("--out", a->out, "the run folder (run.json, stage1/ to stage3/, checkpoints while it runs)");
  map.add_option("--stages", a->stages,
                 "run the first N stages: 1 BRDF mapping (Sec. 4.1), 2 shading-frame mapping (Sec. 4.2), 3 the "
                 "whole surface (Sec. 4.3: patches tiled, sweeps over 2 x 2 blocks move their shared boundaries, "
                 "boundary weights refit against real neighbours); a "
                 "resumed run continues with the later ones")
      ->check(CLI::Range(1, 3))
      ->capture_default_str();
  map.add_flag("--resume", a->resume, "continue the run in --out (same input, gamut and options)");
  map.add_flag("--overwrite", a->overwrite, "start again in an existing run folder, discarding it");
  auto& o = a->options;
  map.add_option("--nh", o.brdf.geometry.n_h, "cells per patch side N_h")
      ->check(CLI::Range(2, 16))
      ->capture_default_str();
  map.add_option("--pitch", o.brdf.geometry.pitch_mm, "grid pitch in mm")
      ->check(CLI::Range(1e-3, 10.0))
      ->capture_default_str();
  map.add_option("--max-height-range", o.brdf.limits.max_height_range_mm, "highest minus lowest vertex, mm")
      ->check(CLI::Range(1e-3, 100.0))
      ->capture_default_str();
  map.add_option("--max-slope", a->max_slope_deg, "steepest facet, degrees")
      ->check(CLI::Range(1.0, 89.0))
      ->capture_default_str();
  map.add_option("--rounds", o.brdf.max_rounds, "most rounds of a representative's alternation")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  map.add_option("--patience", o.brdf.patience, "a representative stops after this many stalled rounds in a row")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  add_turned_start_options(map, o.brdf,
                           "stage 2, a representative started from its stage-1 patch turned into its frame");
  map.add_option("--shape-tolerance", o.shape_tolerance,
                 "heights tier: the largest difference of two unit-norm lobe shapes that share heights")
      ->check(CLI::Range(1e-6, 2.0))
      ->capture_default_str();
  map.add_option("--height-margin", o.height_margin,
                 "a member whose weights-only error exceeds its representative's by more than this (0.02 = 2 "
                 "points) gets height rounds of its own; 'inf' turns them off")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  map.add_option("--height-probes", o.height_probes,
                 "members of a cluster past the margin that try height rounds; the rest try only when one of these "
                 "kept its own heights")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  map.add_option("--member-rounds", o.member_rounds, "height rounds of such a member")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  map.add_option("--weights-tolerance", o.brdf.weights_tolerance,
                 "a weights step of a representative's alternation stops when an iteration lowers its objective by "
                 "less than this fraction")
      ->check(CLI::Range(1e-15, 1e-3))
      ->capture_default_str();
  map.add_option("--refit-tolerance", o.refit_tolerance,
                 "a weights-only refit stops when an iteration lowers its objective by less than this fraction")
      ->check(CLI::Range(1e-15, 1e-3))
      ->capture_default_str();
  map.add_option("--refit-admm-iterations", o.refit_admm_iterations,
                 "ADMM iterations that bring a weights-only refit near its solution before FISTA finishes it")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  map.add_option("--neighbours", a->surface.neighbours,
                 "stage 3: pixels on each side whose relief a pixel's visibility is cast against")
      ->check(CLI::Range(0, 8))
      ->capture_default_str();
  map.add_option("--sweeps", a->surface.max_sweeps,
                 "stage 3: most sweeps over the 2 x 2 blocks that move the patches' shared boundaries (0: none)")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  map.add_option("--sweep-threshold", a->surface.sweep_threshold,
                 "stage 3: a sweep that lowers the mean error by less than this (0.001 = 0.1 points) is the last")
      ->check(CLI::Range(0.0, 0.999))
      ->capture_default_str();
  map.add_option("--block-pixels", o.block_pixels, "members (stage 3: pixels) per checkpointed block")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  map.add_option("--memory-limit", a->memory_limit_gib,
                 "refuse a run estimated above this many GiB (default: the machine's memory)")
      ->check(CLI::Range(1e-6, 1e6));
  map.callback([a, &g, &map] {
    if (!map.get_subcommands().empty()) return;  // 'map patch'
    for (const auto& [value, name] : {std::pair{&a->svbrdf, "--svbrdf"}, {&a->gamut, "--gamut"}, {&a->out, "--out"}})
      if (value->empty()) throw UsageError(std::string(name) + " is required");
    if (a->resume && a->overwrite) throw UsageError("--resume and --overwrite exclude each other");
    auto& options = a->options;
    options.brdf.limits.max_slope_rad = a->max_slope_deg * kPi / 180.0;
    options.brdf.seed = g.seed;
    as_usage([&] { options.validate(); });
    const fs::path out(a->out);
    const Svbrdf svbrdf = read_svbrdf(a->svbrdf);
    const gamut::Gamut gamut = gamut::read_gamut(a->gamut);
    // Absolute paths, so that 'render' and 'report' find the inputs from anywhere.
    const mapping::RunInput svbrdf_input{fs::absolute(a->svbrdf).lexically_normal().string(), fingerprint(a->svbrdf)},
        gamut_input{fs::absolute(a->gamut).lexically_normal().string(), fingerprint(a->gamut)};
    const json settings = options_json(options, a->surface);

    // The run folder: new, resumed (same inputs and options), or replaced.
    mapping::RunManifest run{svbrdf_input, gamut_input, settings, {}, utc_timestamp(), "biscale " BISCALE_VERSION};
    if (fs::exists(out)) {
      if (!a->resume && !a->overwrite)
        throw Error(a->out + ": already exists; pass --resume to continue that run or --overwrite to start again");
      if (a->resume) {
        run = mapping::read_run_manifest(out);
        const std::string run_file = (out / "run.json").string();
        for (const auto& [name, had, now] :
             {std::tuple{"svbrdf", &run.svbrdf, &svbrdf_input}, std::tuple{"gamut", &run.gamut, &gamut_input}})
          if (had->fingerprint != now->fingerprint)
            throw Error(run_file + ": inputs." + name + ": this run was made from another " + name + " (" + had->path +
                        ", " + had->fingerprint + "); use another --out");
        for (const auto& [key, value] : settings.items()) {
          if (!run.options.contains(key))
            throw Error(run_file + ": options." + key + ": this run was made by " + run.software +
                        ", which had no such option, so this version cannot resume it; use another --out, or "
                        "--overwrite to start again");
          if (run.options[key] != value)
            throw Error(run_file + ": options." + key + ": this run used " + run.options[key].dump() + ", not " +
                        value.dump() + "; resume with the run's options or use another --out");
        }
        if (stage_done(run, out, a->stages)) {
          info(g, a->out + ": " +
                      (a->stages == 1 ? "stage 1 is" : "stages 1 to " + std::to_string(a->stages) + " are") +
                      " already done; nothing to resume");
          return;
        }
      } else {
        fs::remove_all(out);
      }
    }
    const std::size_t estimate = mapping::estimate_svbrdf_mapping_bytes(svbrdf, gamut, options);
    const double limit =
        a->memory_limit_gib > 0.0 ? a->memory_limit_gib * double(1ull << 30) : double(physical_memory());
    if (double(estimate) > limit)
      throw Error(a->svbrdf + ": mapping " + std::to_string(svbrdf.width) + " x " + std::to_string(svbrdf.height) +
                  " pixels needs about " + std::to_string(double(estimate) / double(1ull << 30)).substr(0, 5) +
                  " GiB, above the limit of " + std::to_string(limit / double(1ull << 30)).substr(0, 5) +
                  " GiB; map a crop of it, or raise --memory-limit");
    fs::create_directories(out);
    mapping::write_run_manifest(out, run);

    // Stage 1, or the one a resumed run finished; then stage 2 from the
    // file's content, so that a resumed stage 2 starts where a whole run does.
    const int terms = int(gamut.data().basis.size());
    const json provenance = {{"svbrdf", svbrdf_input.fingerprint},
                             {"gamut", gamut_input.fingerprint},
                             {"software", "biscale " BISCALE_VERSION}};
    std::optional<mapping::PatchesFile> previous;
    for (int s = 1; s <= std::min(a->stages, 2); ++s) {
      const std::string name = mapping::kRunStageNames[std::size_t(s - 1)];
      const fs::path stage_dir = out / ("stage" + std::to_string(s));
      if (stage_done(run, out, s)) {
        previous = mapping::read_patches(stage_dir / "patches.bin");
        continue;
      }
      options.checkpoint_dir = out / "checkpoint" / ("stage" + std::to_string(s));
      std::optional<ProgressBar> bar;
      int step = -1;
      const auto progress = [&](int k, std::size_t done, std::size_t total) {
        if (k != step) {
          if (bar) bar->finish();
          bar.emplace(g, "stage " + std::to_string(s) + ": " +
                             (k == 0 ? "representatives (heights tier)" : "pixels (weights tier)"));
          step = k;
        }
        bar->update(done, total);
      };
      const auto t0 = std::chrono::steady_clock::now();
      mapping::SvbrdfMappingTimes times;
      const mapping::SvbrdfMappingResult result =
          s == 1 ? mapping::map_svbrdf(svbrdf, gamut, options, progress, &times)
                 : mapping::map_shading_frames(svbrdf, gamut, mapping::mapping_from(*previous, svbrdf), options,
                                               progress, &times);
      if (bar) bar->finish();
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      json stage_provenance = provenance;
      stage_provenance["stage"] = name;
      previous = mapping::patches_from(result, svbrdf.width, svbrdf.height, options, gamut.data().channels, terms,
                                       stage_provenance);
      const auto [m, pr] = write_stage(stage_dir, *previous, options, s);
      mapping::RunStage& record = run.stages[name] = finished_stage(previous->pixel_count(), m, pr, seconds);
      record.pixels_mapped = result.pixels_mapped;
      record.clusters = result.cluster_heights.size();
      record.height_refits = result.height_refits;
      record.own_heights = result.own_heights;
      record.times = times;
      mapping::write_run_manifest(out, run);
      fs::remove_all(options.checkpoint_dir);
      std::printf(
          "stage %d (%s): %d x %d pixels, %zu mapped in %zu clusters, %zu tried heights of their own (%zu kept); "
          "error mapped mean %.2f%% (p95 %.2f%%, max %.2f%%), printed mean %.2f%% (p95 %.2f%%, max %.2f%%); %.1f s, "
          "%.1f pixels/s\n",
          s, s == 1 ? "BRDF mapping" : "shading frames", svbrdf.width, svbrdf.height, result.pixels_mapped,
          result.cluster_heights.size(), result.height_refits, result.own_heights, 100 * m.mean, 100 * m.p95,
          100 * m.max, 100 * pr.mean, 100 * pr.p95, 100 * pr.max, seconds, double(previous->pixel_count()) / seconds);
      info(g, "wrote " + stage_dir.string() + " (patches.bin, errors.exr, error_mapped.png, error_printed.png)");
      warn_out_of_reach("stage " + std::to_string(s), *previous, stage_dir);
    }
    if (a->stages == 3 && !stage_done(run, out, 3)) {
      // Stage 3: the whole surface, from stage 2's file.
      const fs::path stage_dir = out / "stage3";
      mapping::WholeSurfaceOptions wo = a->surface;
      wo.brdf = options.brdf;
      wo.printable = options.printable;
      wo.block_pixels = options.block_pixels;
      wo.checkpoint_seconds = options.checkpoint_seconds;
      wo.checkpoint_dir = out / "checkpoint" / "stage3";
      const auto t0 = std::chrono::steady_clock::now();
      const mapping::SvbrdfMappingResult framed = mapping::mapping_from(*previous, svbrdf);
      mapping::Surface surface =
          mapping::tile_patches(framed, svbrdf.width, svbrdf.height, int(gamut.data().channels.size()));
      // A bar per phase (and per sweep).
      std::optional<ProgressBar> bar;
      std::pair<mapping::SurfacePhase, int> at{mapping::SurfacePhase::tiled, -1};
      const auto phase_label = [&](mapping::SurfacePhase phase, int sweep) {
        switch (phase) {
          case mapping::SurfacePhase::tiled:
            return std::string("stage 3: the tiled surface's errors");
          case mapping::SurfacePhase::sweep:
            return "stage 3: sweep " + std::to_string(sweep) + " (at most " + std::to_string(wo.max_sweeps) +
                   ") over 2 x 2 blocks";
          case mapping::SurfacePhase::measure:
            return "stage 3: the error after sweep " + std::to_string(sweep);
          case mapping::SurfacePhase::refit:
            break;
        }
        return std::string("stage 3: boundary weights and inks");
      };
      const mapping::SurfaceErrors errors =
          mapping::map_whole_surface(surface, svbrdf, gamut, mapping::MappingDomains(options.brdf).error, wo,
                                     [&](mapping::SurfacePhase phase, int sweep, std::size_t done, std::size_t total) {
                                       if (std::pair{phase, sweep} != at) {
                                         if (bar) bar->finish();
                                         bar.emplace(g, phase_label(phase, sweep));
                                         at = {phase, sweep};
                                       }
                                       bar->update(done, total);
                                     });
      if (bar) bar->finish();
      const mapping::SurfaceLimitsReport limits = mapping::check_limits(surface, options.brdf.limits);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      json stage_provenance = provenance;
      stage_provenance["stage"] = "surface";
      const mapping::PatchesFile patches =
          mapping::surface_patches(surface, errors, framed, options, gamut.data().channels, stage_provenance);
      const mapping::ErrorDistribution b = mapping::error_distribution(errors.before);
      const auto [m, pr] = write_stage(stage_dir, patches, options, 3, &errors.before, [&](const fs::path& dir) {
        mapping::write_surface(
            dir, surface, patches,
            {{"error_before", mapping::error_distribution_json(b)},
             {"error_mapped", mapping::error_distribution_json(mapping::error_distribution(errors.mapped))},
             {"error_printed", mapping::error_distribution_json(mapping::error_distribution(errors.printed))},
             {"sweeps", errors.sweeps},
             {"limits", mapping::limits_json(limits)}});
      });
      mapping::RunStage& record = run.stages["surface"] = finished_stage(patches.pixel_count(), m, pr, seconds);
      record.neighbours = wo.neighbours;
      record.error_before = b;
      record.limits = limits;
      mapping::write_run_manifest(out, run);
      std::printf(
          "stage 3 (whole surface): %d x %d pixels, %d x %d vertices; error with real neighbours: tiled mean %.2f%% "
          "(p95 %.2f%%), %s, mapped mean %.2f%% (p95 %.2f%%, max %.2f%%), printed mean %.2f%% (p95 "
          "%.2f%%, max %.2f%%); steepest facet %.1f degrees (%zu beyond the limit), widest patch relief %.3f mm (%zu "
          "beyond); %.1f s, %.1f pixels/s\n",
          svbrdf.width, svbrdf.height, surface.columns(), surface.rows(), 100 * b.mean, 100 * b.p95,
          sweeps_text(errors.sweeps).c_str(), 100 * m.mean, 100 * m.p95, 100 * m.max, 100 * pr.mean, 100 * pr.p95,
          100 * pr.max, limits.steepest_rad * 180.0 / kPi, limits.steep_facets, limits.widest_relief_mm,
          limits.wide_patches, seconds, double(patches.pixel_count()) / seconds);
      info(g, "wrote " + stage_dir.string() +
                  " (surface.json, heights.exr, patches.bin, errors.exr, error_before.png, error_mapped.png, "
                  "error_printed.png)");
      warn_out_of_reach("stage 3", patches, stage_dir);
    }
    fs::remove_all(out / "checkpoint");
  });
}

}  // namespace

void add_map_commands(CLI::App& app, const GlobalOptions& g) {
  CLI::App* map = app.add_subcommand(
      "map",
      "bi-scale mapping of an SVBRDF: every pixel's BRDF onto a printable patch (stage 1, paper Sec. 4.1), then "
      "into its shading frame (stage 2, Sec. 4.2), then the patches joined into one surface (stage 3, Sec. 4.3); "
      "'map patch' maps one BRDF");
  map->require_subcommand(0, 1);
  add_patch(*map, g);
  add_map_svbrdf(*map, g);
}

}  // namespace biscale::cli
