#pragma once
// The manifest of a `biscale map` run folder, run.json (docs/formats.md,
// "Run folder of biscale map"): its one reader and one writer. The map
// command records each finished stage in it; a resumed run, `render` and
// `report` read it back.
#include <array>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "biscale/mapping/svbrdf_mapping.hpp"
#include "biscale/mapping/whole_surface.hpp"

namespace biscale::mapping {

/// The stages of a run, in order, by the names run.json gives them.
inline constexpr std::array<const char*, 3> kRunStageNames{"brdf", "frames", "surface"};

struct RunInput {
  std::string path;         ///< absolute, where `render` and `report` look for it
  std::string fingerprint;  ///< of its files' names and bytes, what a resume compares
};

/// What a finished stage recorded.
struct RunStage {
  std::size_t pixels = 0;
  ErrorDistribution error_mapped, error_printed;
  double seconds = 0.0;  ///< the whole stage
  std::string finished;  ///< UTC time
  // Stages 1 and 2 (brdf, frames):
  std::size_t pixels_mapped = 0, clusters = 0, height_refits = 0, own_heights = 0;
  SvbrdfMappingTimes times;
  // Stage 3 (surface):
  int neighbours = 0;
  ErrorDistribution error_before;  ///< the tiled surface, before the boundary refit
  SurfaceLimitsReport limits;
};

struct RunManifest {
  RunInput svbrdf, gamut;
  /// Every option that changes the result, by name: a resume must match them.
  nlohmann::json options = nlohmann::json::object();
  std::map<std::string, RunStage> stages;  ///< the finished ones, by name (kRunStageNames)
  std::string created, software;
};

/// A distribution as run.json and surface.json write it (mean, median, p95, max).
nlohmann::json error_distribution_json(const ErrorDistribution& e);
/// Limits as run.json and surface.json write them.
nlohmann::json limits_json(const SurfaceLimitsReport& limits);

/// Reads RUN/run.json. Throws biscale::Error naming the file and field when
/// `run_dir` is no run folder, or its manifest is damaged or of a newer version.
RunManifest read_run_manifest(const std::filesystem::path& run_dir);
/// Writes RUN/run.json atomically.
void write_run_manifest(const std::filesystem::path& run_dir, const RunManifest& run);

}  // namespace biscale::mapping
