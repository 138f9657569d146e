#pragma once
// The effective BRDF of a bi-scale patch (paper Eq. 2, derived in Eqs. 10-16):
//
//   rho_bar(wi, wo) = sum_f rho_f(n_f; wi, wo) gamma_f(wi, wo) (n_f . wi) (n_f . wo) / A(wo)
//
// with the cosine of wi embedded (so a flat patch gives rho cos(theta_i)),
// rho_f the facet's isotropic BRDF turned to its normal n_f. For fixed
// heights it is linear in the facets' BRDFs, hence (Eq. 6) in their basis
// weights: the design matrix holds the coefficient of every (facet, basis
// term) pair, and a patch's effective BRDF is one matrix-vector product.
//
// Every function takes the height field and the visibility separately. With
// the visibility computed for that height field, the result is Eq. 2; with
// the visibility of another (nearby) height field, it is Eq. 2 with the BFVF
// and visible fractions held fixed while normals, areas and cosines follow the
// heights, which is what the height step of BRDF mapping differentiates.
#include <Eigen/Core>
#include <span>
#include <vector>

#include "biscale/core/brdf.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/brdf_models.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {

/// Eq. 3, A(wo) for every outgoing direction of `domain` (mm^2).
std::vector<double> projected_area(const HeightField& field, const FacetVisibility& visibility,
                                   const AngularDomain& domain);

/// rho_bar on every pair of `domain` (rows as BrdfSamples: o * Ni + i), for
/// one isotropic BRDF per facet.
BrdfSamples effective_brdf(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                           std::span<const Brdf> facet_brdfs);

/// rho_bar for facets carrying basis mixtures (Eq. 6): row f of `weights`
/// (facets x terms) holds facet f's weights of the basis BRDFs.
BrdfSamples effective_brdf(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                           std::span<const CookTorrance> basis, const Eigen::MatrixXd& weights);

/// The linear map from facet weights to the effective BRDF: column
/// f * N_m + m is the effective BRDF (flattened BrdfSamples, row 3 p + channel)
/// of basis term m on facet f alone with weight 1.
Eigen::MatrixXd effective_brdf_design(const HeightField& field, const FacetVisibility& visibility,
                                      const AngularDomain& domain, std::span<const CookTorrance> basis);

}  // namespace biscale::mapping
