#pragma once
// BRDF mapping (paper Sec. 4.1): the bi-scale patch -- heights and per-facet
// basis weights -- whose effective BRDF (Eq. 2) best matches one input BRDF
// under the core relative error (Eq. 8).
//
//  1. Initialization: shadowing and masking ignored, every quad planar and
//     the patch a symmetric pyramid, so the facet normals are fixed by
//     floor(N_h / 2) slopes; all facets share one ink BRDF. The slopes are
//     searched on a grid, then refined with L-BFGS; for each slope set the
//     shared weights are solved exactly (bounded least squares), which
//     subsumes the paper's start from the average printable BRDF.
//  2. Alternation, all constraints of step 1 removed and the BFVF included:
//     facet weights by bounded least squares (w >= 0, sum_m w_fm <= 1) with
//     the heights fixed, on the whole error grid (its normal equations built
//     without the design matrix, facet_weights.hpp), so the weights see the
//     very error that is reported; heights by L-BFGS with the weights and the
//     BFVF fixed (the BFVF is recomputed exactly after each height step, and
//     a step that the exact error rejects is halved, at most twice, then
//     dropped). Each
//     height step uses directions of the error grid drawn anew (`step_phi`
//     per theta row): a patch fitted on one fixed sparse grid also fits that
//     grid's gaps. Each round ends with the exact error-grid error of its
//     patch, read off the next weights step's normal equations; the best
//     patch is kept, and the alternation stops when `patience` rounds in a
//     row lower the best error by less than `min_reduction` of itself. Weights
//     fitted on the heights' drawn subset instead fit that subset better
//     and the whole grid worse (docs/architecture.md, "mapping
//     in brief", has the measurements).
//
// Heights are in millimetres; the patch is tiled periodically (an area of one
// BRDF), so opposite edges share heights: N_h^2 free heights, one of them
// fixed at 0 (a constant offset changes nothing). A start tilted by a ramp
// (shading-frame mapping) keeps its ramp; its relief is fitted.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/brdf_models.hpp"
#include "biscale/mapping/height_field.hpp"

namespace biscale::mapping {

/// What the 3D printer can build.
struct ManufacturingLimits {
  double max_height_range_mm = 0.5;  ///< highest vertex minus lowest
  double max_slope_rad = 1.2217;     ///< steepest facet against the base plane (70 degrees)
};

struct BrdfMappingOptions {
  PatchGeometry geometry;  ///< N_h and pitch
  ManufacturingLimits limits;
  ThetaPhiGrid init_grid{3, 12};  ///< domain of the initialization
  /// Domain of the weights steps, of each round's judgement and of the
  /// reported error.
  ThetaPhiGrid error_grid = ThetaPhiGrid::paper();
  /// Directions per theta row of `error_grid` that each height step uses,
  /// drawn anew every round, one per phi stratum.
  int step_phi = 8;
  std::uint64_t seed = 1;       ///< for the draws of step directions
  int fit_subdivisions = 10;    ///< visibility sample points per facet edge during the fit
  int error_subdivisions = 16;  ///< and for the reported error (16 x 16 points per facet)
  double min_reduction = 0.01;  ///< a round that lowers the best error by less than this fraction of it stalls
  /// Stop after this many stalled rounds in a row. The paper stops at the
  /// first; a later round can still find a better basin, while each round
  /// costs a full-grid Gram.
  int patience = 2;
  int max_rounds = 16;
  /// The patience and most rounds of a stage-1 patch turned into its shading
  /// frame (Sec. 4.2): the grid cannot follow the turn, so the start lies far
  /// from its optimum and its rounds go on lowering the error by small steps.
  int frame_patience = 6;
  int frame_rounds = 24;
  /// Diagonal passes when the rounds would stop: from the best patch, each
  /// cell in turn tries its other diagonal (the two facets a cell splits
  /// into), kept where the weights re-solved for it lower the error; a pass
  /// that gains `min_reduction` lets the rounds go on. The paper's fixed
  /// diagonal is 0 passes; a turned patch (`frame_diagonal_passes`) has cells
  /// whose better split the turn left open.
  int diagonal_passes = 0;
  int frame_diagonal_passes = 1;
  /// Alternations from a turned start: its rounds are a random walk (each
  /// draws its own step directions) among local minima, so where the best
  /// patch of one ends above `frame_restart_ratio` times the unrotated
  /// patch's error, the alternation runs again from the same start with the
  /// next seed, up to `frame_starts` in all, and the best is kept.
  int frame_starts = 3;
  double frame_restart_ratio = 1.25;
  int height_iterations = 15;  ///< L-BFGS iterations per height step
  /// A weights step of a patch's facets stops when an iteration lowers its
  /// objective by less than this fraction: the objective is flat along
  /// mixtures that trade one term for another, where tighter tolerances buy
  /// many iterations and no error.
  double weights_tolerance = 1e-9;
  /// Every facet carries the same weights: a height field of one homogeneous
  /// BRDF (paper Fig. 10's "D"), the heights alone shaping the lobe.
  bool one_brdf = false;
  /// Called after each round of the alternation with (round, max_rounds).
  std::function<void(int, int)> on_round;

  /// Throws biscale::Error naming the option that is out of range.
  void validate() const;
};

/// The angular domains of mapping, built once per options.
struct MappingDomains {
  explicit MappingDomains(const BrdfMappingOptions& options);
  AngularDomain init, error;
};

/// One input BRDF sampled (cosine-weighted) on each domain of mapping.
struct MappingTarget {
  BrdfSamples init, error;
};

template <typename CosineWeighted>
MappingTarget sample_target(const CosineWeighted& brdf, const MappingDomains& domains) {
  return {sample_brdf(brdf, domains.init), sample_brdf(brdf, domains.error)};
}

/// A bi-scale patch: the height field and each facet's basis weights
/// (row f of `weights`, facets x terms; Eq. 6).
struct BiscalePatch {
  HeightField field = HeightField::flat({});
  Eigen::MatrixXd weights;
};

/// converged: `patience` rounds in a row below min_reduction; no_progress: the
/// same, and no round improved on the start.
enum class MappingStop { converged, max_rounds, no_progress };
std::string to_string(MappingStop stop);

struct BrdfMappingResult {
  BiscalePatch patch;
  /// Of the start and of the patch returned (the best of the rounds), on the
  /// error domain with fit_subdivisions visibility points.
  double initial_error = 0.0, fit_error = 0.0;
  double error = 0.0;  ///< of the patch returned with error_subdivisions: the reported figure
  int rounds = 0;
  MappingStop stop = MappingStop::converged;
  std::vector<double> round_errors;  ///< error of each round's patch, as fit_error
  /// Alternations run from the start (frame_starts), and the seed of the one returned.
  int starts = 1;
  std::uint64_t seed = 1;
};

/// Step 1 above. `basis`: the ink basis BRDFs.
BiscalePatch initial_patch(const MappingTarget& target, std::span<const CookTorrance> basis,
                           const BrdfMappingOptions& options, const MappingDomains& domains);

/// Step 2 above, from any start with the options' geometry (e.g. the patch of
/// a similar BRDF, as subsampling does).
BrdfMappingResult refine_patch(BiscalePatch start, const MappingTarget& target, std::span<const CookTorrance> basis,
                               const BrdfMappingOptions& options, const MappingDomains& domains);

/// initial_patch, then refine_patch.
BrdfMappingResult map_brdf(const MappingTarget& target, std::span<const CookTorrance> basis,
                           const BrdfMappingOptions& options, const MappingDomains& domains);

/// The core relative error of the patch's effective BRDF, visibility exact
/// with `subdivisions`, against `target` sampled on `domain`.
double patch_error(const BiscalePatch& patch, std::span<const CookTorrance> basis, const BrdfSamples& target,
                   const AngularDomain& domain, int subdivisions);

/// The patch's effective BRDF on `domain`, visibility exact with `subdivisions`.
BrdfSamples patch_brdf(const BiscalePatch& patch, std::span<const CookTorrance> basis, const AngularDomain& domain,
                       int subdivisions);

}  // namespace biscale::mapping
