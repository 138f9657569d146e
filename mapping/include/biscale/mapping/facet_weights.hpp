#pragma once
// The weights step of BRDF mapping (paper Sec. 4.1): with the heights fixed,
// the effective BRDF is linear in the facets' basis weights (Eq. 6), so the
// weights closest to a target under the core relative error are a bounded
// least-squares problem: w >= 0 and sum_m w_fm <= 1 on every facet.
#include <Eigen/Core>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf_error.hpp"

namespace biscale::mapping {

struct FacetWeights {
  Eigen::VectorXd weights;  ///< facet f, term m at f * terms + m
  double error = 0.0;       ///< core relative error of the result against the target
};

/// `design` from effective_brdf_design on `domain` with `terms` basis BRDFs.
FacetWeights solve_facet_weights(const Eigen::MatrixXd& design, int terms, const BrdfSamples& target,
                                 const AngularDomain& domain);

}  // namespace biscale::mapping
