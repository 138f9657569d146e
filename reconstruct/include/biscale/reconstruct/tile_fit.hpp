#pragma once
// Fitting one tile's BRDF (reconstruction step 3): the isotropic
// Cook-Torrance model of the core, fitted with Ceres to the traces of the
// tile's interior pixels at once, through the forward model of the linear
// light (the same quadrature the virtual lab renders with).
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "biscale/core/brdf_models.hpp"
#include "biscale/core/progress.hpp"
#include "biscale/reconstruct/tile_samples.hpp"

namespace biscale::reconstruct {

/// A tile's measured traces: per pixel, per frame, the frame's RGB value and
/// whether the HDR merge trusted it.
struct TileTraces {
  std::vector<PixelSample> pixels;
  std::vector<std::vector<Rgb>> values;  ///< [pixel][frame]
  std::vector<std::vector<bool>> valid;  ///< [pixel][frame]
};

struct FitOptions {
  /// Frame value per unit radiance and second at full relative illumination
  /// (a radiometric calibration of the camera; the virtual lab's sensitivity).
  double radiometric_scale = 1.0;
  int max_pixels = 8;      ///< pixels of the tile used, evenly spread
  int nodes_per_side = 8;  ///< quadrature of the forward model
  double noise = 0.01;     ///< relative noise of a value, for the residual scale
  int max_iterations = 60;
  /// Holds Schlick's f0 at this value (fit_shared_f0 finds one for a whole
  /// chart). One camera view sees every tile's highlight at nearly one
  /// half-angle (the chart subtends a few degrees), so one tile's traces fix
  /// ks * F there but hardly the Fresnel curve's shape.
  std::optional<double> fixed_f0;
  /// Throws biscale::Error naming the field that is out of range.
  void validate() const;
};

struct TileFit {
  CookTorrance brdf;
  double cost = 0.0;          ///< the solver's final (robust) cost
  double rms_residual = 0.0;  ///< relative to the values, over the used observations
  int pixels_used = 0;
  int observations = 0;  ///< trusted (pixel, frame) pairs used
  bool converged = false;
  std::vector<std::string> flags;  ///< "saturated", "low-signal", "few-pixels", "not-converged"
};

/// Initializes from the traces (diffuse albedo from the trace floor, specular
/// scale from the peak), then solves a bounded robust (Cauchy) least-squares
/// problem; the quadrature follows the fitted roughness (a second solve when
/// it moved).
TileFit fit_tile(const capture::Rig& rig, const TileTraces& traces, const FitOptions& options);

/// One Schlick f0 for many tiles (a chart's common base coat): the value in
/// [0.02, 1] that minimizes the sum of the tiles' fit costs with f0 held
/// there, every tile keeping its own kd, ks and roughness (a profile
/// likelihood). A scan, then golden-section search in the best bracket to
/// 0.001: shared_f0_evaluations() sums of costs, each reported to
/// `progress`; deterministic for any thread count.
struct SharedF0 {
  double f0 = 0.0;
  double cost = 0.0;  ///< the sum at f0
  /// The f0 evaluated whose sums lie within 1% of the best: how sharply the
  /// traces determine it (one view far from grazing sees a nearly constant
  /// Fresnel term, and the range is wide).
  double low = 0.0, high = 0.0;
  std::vector<std::pair<double, double>> profile;  ///< every (f0, sum of costs) evaluated, by f0
  int tiles = 0;
};
SharedF0 fit_shared_f0(const capture::Rig& rig, std::span<const TileTraces> tiles, const FitOptions& options,
                       const ProgressCallback& progress = {});
int shared_f0_evaluations();

}  // namespace biscale::reconstruct
