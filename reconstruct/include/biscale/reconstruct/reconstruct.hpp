#pragma once
// The whole reconstruction of a captured chart: registration, geometry, one
// fit per tile (in parallel), and the measurements file with a contact sheet.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "biscale/core/progress.hpp"
#include "biscale/reconstruct/registration.hpp"
#include "biscale/reconstruct/tile_fit.hpp"

namespace biscale::reconstruct {

struct TileMeasurement {
  int tile = 0;
  TileFit fit;
  Rgb captured_mean = Rgb::Zero();  ///< mean trace value of the used pixels
  Rgb fitted_mean = Rgb::Zero();    ///< the same through the fitted BRDF
};

/// One camera pixel's own fit (the per-pixel option), for inspection.
struct PixelFit {
  int x = 0, y = 0;  ///< camera pixel
  int tile = 0;
  TileFit fit;
};

/// Wall-clock seconds per stage, for progress reports and benchmarks.
struct StageTimes {
  double registration = 0.0, reading = 0.0, f0 = 0.0, fitting = 0.0;
};

struct Measurements {
  ChartPose pose;
  std::vector<TileMeasurement> tiles;  ///< chart order
  std::vector<PixelFit> pixels;        ///< per-pixel fits, when asked for
  int camera_width = 0, camera_height = 0;
  /// Without fit.fixed_f0: the chart's one f0 and how it was found.
  std::optional<SharedF0> shared_f0;
  nlohmann::json provenance;
  StageTimes times;
};

struct ReconstructOptions {
  FitOptions fit;
  /// Also fits every used pixel on its own, as the paper did before averaging
  /// per tile; write_measurements then writes the parameter maps.
  bool per_pixel = false;
  /// Without fit.fixed_f0: false, every tile fits its own f0; true, the
  /// chart's one f0 (the base coat's) is fitted jointly (fit_shared_f0) on
  /// f0_tiles well-registered tiles, evenly spread over the chart, and then
  /// held in every tile's fit.
  bool shared_f0 = false;
  int f0_tiles = 128;
  /// Over the f0 fit (each evaluation counting f0_tiles) and then the tiles.
  ProgressCallback progress;
  /// Throws biscale::Error naming the field that is out of range (fit's).
  void validate() const;
};

/// Throws biscale::Error for a session that is incomplete, has other frames
/// than its rig's positions, frames of another size, or was captured of
/// another chart (by the chart path recorded in its context).
Measurements reconstruct_session(const std::filesystem::path& session_dir, const charts::InkChart& chart,
                                 const std::filesystem::path& chart_path, const ReconstructOptions& options);

/// measurements.json (docs/formats.md, "measurements"), contact_sheet.png
/// and, with per-pixel fits, pixel_fits.exr, written atomically into `dir`.
void write_measurements(const std::filesystem::path& dir, const Measurements& m, const charts::InkChart& chart,
                        bool overwrite);

}  // namespace biscale::reconstruct
