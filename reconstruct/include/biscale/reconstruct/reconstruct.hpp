#pragma once
// The whole reconstruction of a captured chart: registration, geometry, one
// fit per tile (in parallel), and the measurements file with a contact sheet.
#include <filesystem>
#include <nlohmann/json.hpp>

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

struct Measurements {
  ChartPose pose;
  std::vector<TileMeasurement> tiles;  ///< chart order
  nlohmann::json provenance;
};

struct ReconstructOptions {
  FitOptions fit;
  ProgressCallback progress;
};

/// Throws biscale::Error for a session that is incomplete, has other frames
/// than its rig's positions, frames of another size, or was captured of
/// another chart (by the chart path recorded in its context).
Measurements reconstruct_session(const std::filesystem::path& session_dir, const charts::InkChart& chart,
                                 const std::filesystem::path& chart_path, const ReconstructOptions& options);

/// measurements.json (docs/formats.md, "measurements") and contact_sheet.png,
/// written atomically into `dir`.
void write_measurements(const std::filesystem::path& dir, const Measurements& m, const charts::InkChart& chart,
                        bool overwrite);

}  // namespace biscale::reconstruct
