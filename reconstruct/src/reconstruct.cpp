#include "biscale/reconstruct/reconstruct.hpp"

#include <tbb/parallel_for.h>

#include <atomic>
#include <chrono>

#include "biscale/capture/linear_light.hpp"
#include "biscale/capture/session.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/provenance.hpp"
#include "biscale/reconstruct/tile_samples.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace biscale::reconstruct {
namespace {

constexpr const char* kFormat = "biscale-measurements";

json f0_record(const std::optional<double>& given, const std::optional<SharedF0>& shared) {
  if (given) return {{"value", *given}, {"source", "given"}};
  if (!shared) return {{"value", nullptr}, {"source", "per tile"}};
  json profile = json::array();
  for (const auto& [f0, cost] : shared->profile) profile.push_back({f0, cost});
  return {{"value", shared->f0},
          {"source", "shared fit"},
          {"tiles", shared->tiles},
          {"within_1_percent", {shared->low, shared->high}},
          {"profile", profile}};
}

}  // namespace

void ReconstructOptions::validate() const {
  fit.validate();
  if (f0_tiles < 1 || f0_tiles > 100000)
    throw Error("reconstruct options: f0_tiles must be 1 to 100000, not " + std::to_string(f0_tiles));
}

Measurements reconstruct_session(const fs::path& session_dir, const charts::InkChart& chart, const fs::path& chart_path,
                                 const ReconstructOptions& options) {
  options.validate();
  const capture::Session session = capture::read_session(session_dir);
  const std::string where = (session_dir / "session.json").string();
  const capture::Rig& rig = session.rig;
  const auto& frames = session.frames;
  if (!session.complete())
    throw Error(where + ": the session has " + std::to_string(frames.size()) + " of its rig's " +
                std::to_string(rig.positions.size()) + " frames; finish it with 'biscale capture --resume'");
  if (session.context.is_object() && session.context.contains("chart")) {
    const fs::path recorded = session.context["chart"].get<std::string>();
    if (fs::exists(recorded) && fs::exists(chart_path) && !fs::equivalent(recorded, chart_path))
      throw Error(where + ": the session was captured of " + recorded.string() + ", not of " + chart_path.string());
  }
  Measurements m;
  m.camera_width = rig.camera.width;
  m.camera_height = rig.camera.height;
  auto clock = std::chrono::steady_clock::now();
  const auto lap = [&clock] {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - clock).count();
    clock = now;
    return s;
  };
  m.pose = register_chart(rig, chart, session_mean_image(session_dir), session_dir.string());
  const std::vector<TileSamples> samples = tile_samples(rig, chart, m.pose);
  const std::vector<bool> poor = poorly_registered(chart, samples, m.pose.position_error_px());
  m.times.registration = lap();

  // The pixels each tile's fit uses, evenly spread over its interior.
  std::vector<std::vector<PixelSample>> used(samples.size());
  for (std::size_t t = 0; t < samples.size(); ++t) {
    const auto& px = samples[t].pixels;
    const int want = std::min<int>(int(px.size()), options.fit.max_pixels);
    for (int k = 0; k < want; ++k) used[t].push_back(px[std::size_t((k + 0.5) * double(px.size()) / want)]);
  }
  // Stream the frames, keeping only those pixels' values.
  std::vector<TileTraces> traces(samples.size());
  for (std::size_t t = 0; t < samples.size(); ++t) {
    traces[t].pixels = used[t];
    traces[t].values.assign(used[t].size(), std::vector<Rgb>(frames.size()));
    traces[t].valid.assign(used[t].size(), std::vector<bool>(frames.size()));
  }
  std::vector<fs::path> files;
  for (const auto& f : frames) files.push_back(f.file);
  capture::read_session_frames(files, [&](std::size_t f, const capture::SessionFrame& frame) {
    if (frame.radiance.width != rig.camera.width || frame.radiance.height != rig.camera.height)
      throw Error(files[f].string() + ": frame is " + std::to_string(frame.radiance.width) + " x " +
                  std::to_string(frame.radiance.height) + ", the rig's camera " + std::to_string(rig.camera.width) +
                  " x " + std::to_string(rig.camera.height));
    for (std::size_t t = 0; t < samples.size(); ++t)
      for (std::size_t p = 0; p < used[t].size(); ++p) {
        const PixelSample& s = used[t][p];
        traces[t].values[p][f] =
            Rgb(frame.radiance.at(s.x, s.y, 0), frame.radiance.at(s.x, s.y, 1), frame.radiance.at(s.x, s.y, 2));
        traces[t].valid[p][f] = frame.valid.at(s.x, s.y) > 0.5f;
      }
  });
  m.times.reading = lap();

  FitOptions fit = options.fit;
  std::size_t done_units = 0, total_units = samples.size();
  if (!fit.fixed_f0 && options.shared_f0) {
    std::vector<std::size_t> good;
    for (std::size_t t = 0; t < samples.size(); ++t)
      if (!poor[t] && !traces[t].pixels.empty()) good.push_back(t);
    if (good.empty()) throw Error(where + ": no tile is registered well enough to fit the chart's f0; give --f0");
    const std::size_t want = std::min<std::size_t>(good.size(), std::size_t(options.f0_tiles));
    std::vector<TileTraces> subset;
    for (std::size_t k = 0; k < want; ++k) subset.push_back(traces[good[std::size_t((k + 0.5) * good.size() / want)]]);
    total_units += std::size_t(shared_f0_evaluations()) * want;
    m.shared_f0 = fit_shared_f0(rig, subset, fit, [&](std::size_t done, std::size_t) {
      if (options.progress) options.progress(done * want, total_units);
    });
    done_units = std::size_t(shared_f0_evaluations()) * want;
    fit.fixed_f0 = m.shared_f0->f0;
  }
  m.times.f0 = lap();

  m.tiles.resize(samples.size());
  std::vector<std::vector<PixelFit>> pixel_fits(options.per_pixel ? samples.size() : 0);
  std::atomic<std::size_t> done{0};
  tbb::parallel_for(std::size_t(0), samples.size(), [&](std::size_t t) {
    TileMeasurement& tm = m.tiles[t];
    tm.tile = int(t);
    tm.fit = fit_tile(rig, traces[t], fit);
    if (poor[t]) tm.fit.flags.push_back("poorly-registered");
    if (options.per_pixel)
      for (std::size_t p = 0; p < traces[t].pixels.size(); ++p) {
        const TileTraces one{{traces[t].pixels[p]}, {traces[t].values[p]}, {traces[t].valid[p]}};
        PixelFit pf{traces[t].pixels[p].x, traces[t].pixels[p].y, int(t), fit_tile(rig, one, fit)};
        std::erase(pf.fit.flags, "few-pixels");  // one pixel is what was asked for
        pixel_fits[t].push_back(std::move(pf));
      }
    std::size_t n = 0;
    for (std::size_t p = 0; p < traces[t].pixels.size(); ++p)
      for (std::size_t f = 0; f < frames.size(); ++f) {
        if (!traces[t].valid[p][f]) continue;
        const PixelSample& s = traces[t].pixels[p];
        tm.captured_mean += traces[t].values[p][f];
        tm.fitted_mean += capture::linear_light_radiance(tm.fit.brdf, tm.fit.brdf.alpha, s.world_mm, s.view, rig.light,
                                                         rig.positions[f], options.fit.nodes_per_side) *
                          options.fit.radiometric_scale * s.vignetting;
        ++n;
      }
    if (n) tm.captured_mean /= double(n), tm.fitted_mean /= double(n);
    if (options.progress) options.progress(done_units + ++done, total_units);
  });
  for (auto& fits : pixel_fits) m.pixels.insert(m.pixels.end(), fits.begin(), fits.end());
  m.times.fitting = lap();
  m.provenance = {{"session", fs::absolute(session_dir).lexically_normal().string()},
                  {"chart", fs::absolute(chart_path).lexically_normal().string()},
                  {"date", utc_timestamp()},
                  {"software", std::string("biscale ") + BISCALE_VERSION},
                  {"radiometric_scale", options.fit.radiometric_scale},
                  {"f0", f0_record(options.fit.fixed_f0, m.shared_f0)},
                  {"max_pixels", options.fit.max_pixels},
                  {"per_pixel", options.per_pixel}};
  return m;
}

void write_measurements(const fs::path& dir, const Measurements& m, const charts::InkChart& chart, bool overwrite) {
  json tiles = json::array();
  for (const TileMeasurement& tm : m.tiles) {
    const charts::ChartTile& t = chart.tiles[std::size_t(tm.tile)];
    json values = json::array();
    for (int l : t.levels) values.push_back(chart.options.inks.level_value(l));
    json j = {{"index", t.index},
              {"kind", t.kind},
              {"levels", t.levels},
              {"values", values},
              {"brdf", analytic_to_json(Brdf(tm.fit.brdf))},
              {"rms_residual", tm.fit.rms_residual},
              {"pixels", tm.fit.pixels_used},
              {"observations", tm.fit.observations},
              {"converged", tm.fit.converged},
              {"flags", tm.fit.flags}};
    if (t.kind == "control") j["control"] = t.control;
    tiles.push_back(std::move(j));
  }
  const json out = {{"format", kFormat},
                    {"version", 1},
                    {"inks", {{"channels", chart.options.inks.channels}, {"levels", chart.options.inks.levels}}},
                    {"registration",
                     {{"reprojection_rms_px", m.pose.reprojection_rms_px},
                      {"position_error_px", m.pose.position_error_px()},
                      {"found_markers", m.pose.detection.found_ids},
                      {"missing_markers", m.pose.detection.missing_ids},
                      {"chart_rotation_rad", m.pose.in_plane_rotation()},
                      {"chart_tilt_rad", m.pose.tilt()},
                      {"chart_origin_mm",
                       {m.pose.chart_to_world_translation.x(), m.pose.chart_to_world_translation.y(),
                        m.pose.chart_to_world_translation.z()}}}},
                    {"provenance", m.provenance},
                    {"pixel_fits", m.pixels.empty() ? json(nullptr) : json("pixel_fits.exr")},
                    {"tiles", tiles}};
  // Contact sheet: per tile, the captured mean (left) beside the fit's (right).
  constexpr int kCell = 12;
  ImageF sheet(chart.cols * 2 * kCell, chart.rows * kCell, 3);
  for (const TileMeasurement& tm : m.tiles) {
    const charts::ChartTile& t = chart.tiles[std::size_t(tm.tile)];
    for (int y = 0; y < kCell - 1; ++y)
      for (int x = 0; x < 2 * kCell - 1; ++x) {
        const Rgb& c = x < kCell ? tm.captured_mean : tm.fitted_mean;
        for (int ch = 0; ch < 3; ++ch) sheet.at(t.col * 2 * kCell + x, t.row * kCell + y, ch) = float(c[ch]);
      }
  }
  double brightest = 0.0;
  for (const TileMeasurement& tm : m.tiles) brightest = std::max(brightest, tm.captured_mean.maxCoeff());
  // Per-pixel parameter maps in camera pixels; "fitted" is 1 where a pixel
  // was fitted, "flagged" where that fit carries a quality flag.
  static const std::vector<std::string> kMapChannels = {"kd.R",  "kd.G", "kd.B",         "ks.R", "ks.G",   "ks.B",
                                                        "alpha", "f0",   "rms_residual", "tile", "fitted", "flagged"};
  ImageF maps;
  if (!m.pixels.empty()) {
    maps = ImageF(m.camera_width, m.camera_height, int(kMapChannels.size()));
    for (const PixelFit& p : m.pixels) {
      const CookTorrance& b = p.fit.brdf;
      const float v[] = {float(b.kd[0]), float(b.kd[1]), float(b.kd[2]),
                         float(b.ks[0]), float(b.ks[1]), float(b.ks[2]),
                         float(b.alpha), float(b.f0),    float(p.fit.rms_residual),
                         float(p.tile),  1.0f,           p.fit.flags.empty() ? 0.0f : 1.0f};
      for (std::size_t c = 0; c < kMapChannels.size(); ++c) maps.at(p.x, p.y, int(c)) = v[c];
    }
  }
  write_directory_atomically(dir, overwrite, [&](const fs::path& tmp) {
    json_util::write_file(tmp / "measurements.json", out);
    write_png(tmp / "contact_sheet.png", sheet, brightest > 0 ? 1.0 / brightest : 1.0);
    if (!maps.data.empty())
      write_exr(tmp / "pixel_fits.exr", maps, kMapChannels, {{"format", "biscale-pixel-fits"}, {"version", "1"}});
  });
}

}  // namespace biscale::reconstruct
