#pragma once
// Ink quantization (paper Sec. 3, end of Sec. 5): every facet's basis weights
// go to the printable ink combination nearest in BRDF through the gamut's
// lookup table; the patch's error is reported before and after.
#include <span>
#include <vector>

#include "biscale/core/image_io.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/facet_weights.hpp"

namespace biscale::mapping {

/// Printable weights of a whole patch, chosen for the patch's error rather
/// than each facet's own nearest ink: no facet is left with weights that no
/// ink prints (all zero, say) when the facets around it compensate.
struct PrintableOptions {
  int candidates = 8;    ///< inks tried per facet and sweep: the nearest to its best weights
  int max_sweeps = 100;  ///< most sweeps over the facets; they stop once one changes nothing
  /// ... or lowers the patch's relative error by less than this (1e-5: a thousandth of a point)
  double tolerance = 1e-5;
  void validate() const;
};

struct PrintableWeights {
  Eigen::VectorXd weights;              ///< stacked as FacetWeights holds them: the inks' weights
  std::vector<gamut::InkMatch> facets;  ///< per facet: its ink (error: against the facet's mapped weights)
  double error = 0.0;                   ///< core relative error of `weights` under the equations
};

/// Starts every facet at the ink nearest its `mapped` weights (the gamut's
/// lookup), or at `start` (a lookup entry per facet, e.g. a neighbouring
/// pixel's inks on the same heights) where that gives the lower error, then
/// sweeps the facets in order: for each, the inks nearest the weights that
/// would be best for it with the others fixed are tried, and the one that
/// lowers the patch's error most is kept; where one ink on every facet
/// (one_ink_weights) ends lower, the sweeps also run from it, and the lower
/// result is kept. The error never rises above that of the plain nearest-ink
/// quantization, nor above that of one_ink_weights.
PrintableWeights printable_weights(const WeightNormalEquations& equations, const Eigen::VectorXd& mapped,
                                   const gamut::Gamut& gamut, const PrintableOptions& options = {},
                                   std::span<const int> start = {});

/// One ink combination on every facet: the lookup table's entry whose
/// weights, on all facets, give the patch the least error under the
/// equations, tried exhaustively (each costs a quadratic form in the basis'
/// terms: shared_facet_equations).
PrintableWeights one_ink_weights(const WeightNormalEquations& equations, const gamut::Gamut& gamut);

struct InkAssignment {
  BiscalePatch printed;                 ///< the patch with each facet's weights those of its ink
  std::vector<gamut::InkMatch> facets;  ///< per facet: the ink combination and its lookup error
  double error_before = 0.0;            ///< the mapped patch against the target
  double error_after = 0.0;             ///< the printed patch against the target
};

/// Quantizes `patch` (weights of `gamut`'s basis) by printable_weights and
/// evaluates both errors against `target` on `domain`, visibility exact with
/// `subdivisions`.
InkAssignment assign_inks(const BiscalePatch& patch, const gamut::Gamut& gamut, const BrdfSamples& target,
                          const AngularDomain& domain, int subdivisions);

/// BRDF slices (core/brdf_slice.hpp layout) of one height field carrying
/// each of `weight_sets` (facets x terms): fixed `wo`, every light direction,
/// effective BRDF with the cosine of wi, as paper Fig. 9. One visibility
/// computation serves all sets.
std::vector<ImageF> render_patch_slices(const HeightField& field, std::span<const CookTorrance> basis,
                                        std::span<const Eigen::MatrixXd> weight_sets, const Vec3& wo, int size,
                                        int subdivisions);

}  // namespace biscale::mapping
