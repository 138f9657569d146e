#pragma once
// BRDF mapping of every pixel of an SVBRDF (paper Sec. 4.1, with its
// "Subsampling"), each pixel's unrotated BRDF, in two tiers:
//
//  1. Heights tier: pixels whose lobe shapes agree share a height field. The
//     shape is the pixel's luminance (cosine-weighted) on a small domain,
//     scaled to unit norm, so colour and albedo drop out: the heights depend
//     on the lobes, the weights absorb colour. A greedy cover in pixel order
//     makes a pixel the representative of a new cluster when no earlier
//     representative lies within `shape_tolerance` of it.
//  2. Weights tier: every pixel, its representative included, gets the
//     bounded weights of its own target on its cluster's heights from the
//     shared Gram (shared_weights.hpp), warm-started at the representative's
//     weights, and its inks by printable_weights. A member whose error
//     exceeds its representative's by more than `height_margin` gets
//     `member_rounds` height rounds of its own from the representative's
//     patch (refine_patch), kept when they lower its error by half the
//     margin or more; the first
//     `height_probes` of a cluster do, the others only when one of those
//     kept its heights (a cluster limited by colour gains nothing from them).
//
// Shading-frame mapping (Sec. 4.2) of every pixel runs the same two tiers on
// the pixels' rotated BRDFs (Eq. 1, normal and tangent maps): their lobes in
// the global frame are clustered alike, a representative's patch is refined
// from a rotated start, and members refit their weights on it. The
// representatives of one 8 x 8 pixel tile and one stage-1 cluster form a
// chain, in serpentine order over the tile: each starts from the refined
// patch of the one before it turned into its own frame (rotate_patch), the
// first from its unrotated patch rotated (map_shading_frame). Pixels in the
// identity frame (normal +Z, tangent +X or an isotropic BRDF) keep their
// BRDF mapping.
//
// Every reported error is on the options' error grid with error_subdivisions
// visibility points, exactly (the Gram of the final heights). The result of
// a pixel depends on nothing but its target, its cluster and, in stage 2,
// the representatives before its own in their chain, all fixed by the input,
// so it is the same on any thread count and after any resume.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/ink_assignment.hpp"

namespace biscale::mapping {

struct SvbrdfMappingOptions {
  BrdfMappingOptions brdf;  ///< the representatives' mapping (and its domains)
  /// Heights tier: the largest distance of two unit-norm lobe shapes that
  /// share heights.
  double shape_tolerance = 0.05;
  ThetaPhiGrid shape_grid{3, 8};  ///< domain of the lobe shapes
  /// A member whose weights-only error exceeds its representative's by more
  /// than this (absolute, 0.02 = 2 points) gets height rounds of its own,
  /// kept when they gain half of it; infinity turns them off.
  double height_margin = 0.02;
  /// Members of a cluster past the margin that try height rounds; the rest
  /// of the cluster's try only when one of these kept its own heights.
  int height_probes = 3;
  int member_rounds = 2;
  double refit_tolerance = 1e-9;  ///< FISTA's relative objective decrease at which a refit stops
  /// ADMM iterations that bring a refit near its solution before FISTA
  /// finishes it (refit_weights); they change its speed, and its result only
  /// within the tolerance.
  int refit_admm_iterations = kAdmmIterations;
  PrintableOptions printable;
  int block_pixels = 1024;  ///< pixels per checkpointed block of a cluster's members
  /// During a block's height rounds, the members done so far are saved once
  /// this many seconds have passed since the last save, so that a kill loses
  /// about that much (the results do not depend on it).
  double checkpoint_seconds = 30.0;
  /// Where finished representatives and blocks are kept (empty: nowhere);
  /// work found there is loaded instead of redone.
  std::filesystem::path checkpoint_dir;

  void validate() const;
};

/// The heights tier.
struct ShapeClusters {
  std::vector<std::uint32_t> label;           ///< per pixel, row-major
  std::vector<std::uint32_t> representative;  ///< per cluster, the pixel its heights were mapped for
  std::vector<bool> isotropic;                ///< per cluster: every member isotropic
};

/// Clusters the SVBRDF's unrotated BRDFs by lobe shape (step 1 above).
ShapeClusters cluster_by_shape(const Svbrdf& svbrdf, const SvbrdfMappingOptions& options);

struct PixelMapping {
  std::uint32_t cluster = 0;
  bool height_rounds = false;  ///< whether it tried height rounds of its own
  /// The pixel's own heights when its height rounds won (on its cluster's
  /// cells and their diagonals, from which they were refined), else empty:
  /// its cluster's representative patch's heights.
  std::vector<double> own_heights;
  Eigen::VectorXd weights;         ///< mapped, facet f term m at f * terms + m
  std::vector<std::uint8_t> inks;  ///< facet f channel c at f * channels + c
  double mapped_error = 0.0, printed_error = 0.0;
};

struct SvbrdfMappingResult {
  ShapeClusters clusters;
  std::vector<HeightField> cluster_heights;  ///< per cluster, its representative's heights
  std::vector<PixelMapping> pixels;          ///< row-major
  std::size_t pixels_mapped = 0;             ///< pixels this stage mapped (the others kept an earlier stage's)
  std::size_t height_refits = 0;             ///< of those, members that tried height rounds of their own
  std::size_t own_heights = 0;               ///< and kept them
};

/// A pixel's patch in `result`: its heights (own or its cluster's) and weights.
BiscalePatch pixel_patch(const SvbrdfMappingResult& result, std::size_t pixel);

/// The distribution of per-pixel errors that runs and benchmarks report.
struct ErrorDistribution {
  double mean = 0.0, median = 0.0, p95 = 0.0, max = 0.0;
};
/// Of `errors` (all zero when empty); quantiles are the nearest sample.
ErrorDistribution error_distribution(std::vector<double> errors);

/// What each stage of map_svbrdf costs, for benchmarks.
struct SvbrdfMappingTimes {
  double clustering = 0.0, representatives = 0.0, designs = 0.0, members = 0.0;
};

/// Called with (stage, done, total): stage 0 representatives, 1 pixels.
using SvbrdfProgress = std::function<void(int stage, std::size_t done, std::size_t total)>;

/// The estimated peak bytes of mapping `svbrdf` with `options` (the designs
/// held at once, the results), to refuse a run before any work.
std::size_t estimate_svbrdf_mapping_bytes(const Svbrdf& svbrdf, const gamut::Gamut& gamut,
                                          const SvbrdfMappingOptions& options);

/// BRDF mapping, steps 1 and 2 above on every pixel's unrotated BRDF; in
/// parallel (TBB).
SvbrdfMappingResult map_svbrdf(const Svbrdf& svbrdf, const gamut::Gamut& gamut, const SvbrdfMappingOptions& options,
                               const SvbrdfProgress& progress = {}, SvbrdfMappingTimes* times = nullptr);

/// Whether shading-frame mapping maps pixel `pixel` (row-major): its normal
/// is not +Z, or its BRDF is anisotropic and its tangent not +X.
bool is_framed(const Svbrdf& svbrdf, std::size_t pixel);

/// What shading-frame mapping fits for pixel `pixel`: its BRDF in its frame
/// (Eq. 1); an isotropic BRDF, the same in every frame of its normal, in the
/// one that turns its patch least (least_turned_frame).
RotatedBrdf shading_frame_target(const Svbrdf& svbrdf, std::size_t pixel);

/// Shading-frame mapping of every pixel not in the identity frame, from
/// `unrotated` (map_svbrdf's result for the same SVBRDF and options); the
/// other pixels keep theirs. The result holds the clusters still used, those
/// of `unrotated` first. Throws biscale::Error naming the pixel whose normal
/// is tilted more than the limits' steepest facet.
SvbrdfMappingResult map_shading_frames(const Svbrdf& svbrdf, const gamut::Gamut& gamut,
                                       const SvbrdfMappingResult& unrotated, const SvbrdfMappingOptions& options,
                                       const SvbrdfProgress& progress = {}, SvbrdfMappingTimes* times = nullptr);

}  // namespace biscale::mapping
