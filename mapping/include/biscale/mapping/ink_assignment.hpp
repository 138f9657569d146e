#pragma once
// Ink quantization (paper Sec. 3, end of Sec. 5): every facet's basis weights
// go to the printable ink combination nearest in BRDF through the gamut's
// lookup table; the patch's error is reported before and after.
#include <vector>

#include "biscale/core/image_io.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"

namespace biscale::mapping {

struct InkAssignment {
  BiscalePatch printed;                 ///< the patch with each facet's weights those of its ink
  std::vector<gamut::InkMatch> facets;  ///< per facet: the ink combination and its lookup error
  double error_before = 0.0;            ///< the mapped patch against the target
  double error_after = 0.0;             ///< the printed patch against the target
};

/// Quantizes `patch` (weights of `gamut`'s basis) and evaluates both errors
/// against `target` on `domain`, visibility exact with `subdivisions`.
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
