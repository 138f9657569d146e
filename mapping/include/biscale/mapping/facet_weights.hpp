#pragma once
// The weights step of BRDF mapping (paper Sec. 4.1): with the heights fixed,
// the effective BRDF is linear in the facets' basis weights (Eq. 6), so the
// weights closest to a target under the core relative error are a bounded
// least-squares problem: w >= 0 and sum_m w_fm <= 1 on every facet.
#include <Eigen/Core>
#include <span>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/brdf_models.hpp"
#include "biscale/core/nnls.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {

/// The weights step's least squares in normal form: the metric's weighted
/// squared error of weights w is w' gram w - 2 w' rhs + norm2, and its ratio
/// to norm2 is the squared core relative error.
struct WeightNormalEquations {
  Eigen::MatrixXd gram;
  Eigen::VectorXd rhs;
  double norm2 = 0.0;  ///< the target's weighted squared norm
};

/// From `design` (effective_brdf_design on `domain`).
WeightNormalEquations weight_normal_equations(const Eigen::MatrixXd& design, const BrdfSamples& target,
                                              const AngularDomain& domain);

/// The same, straight from the patch without the design matrix, which on the
/// paper's 160,000 pairs would take 1.2 GB: every basis term is kd/pi + ks
/// sigma_m (sigma_m its specular factor), so a pair's three channel rows are
/// combinations of one value per facet and one per (facet, term), and the
/// Gram matrix needs one rank update over the pairs instead of three; on a
/// symmetric domain over half of them, each mirror pair folded into its
/// pair's row by reciprocity. Pairs are summed in a fixed order, whatever
/// the thread count.
WeightNormalEquations weight_normal_equations(const HeightField& field, const FacetVisibility& visibility,
                                              const AngularDomain& domain, std::span<const CookTorrance> basis,
                                              const BrdfSamples& target);

struct FacetWeights {
  Eigen::VectorXd weights;  ///< facet f, term m at f * terms + m
  double error = 0.0;       ///< core relative error of the result against the target
};

/// The bounded solution for `terms` basis BRDFs per facet. The iterative
/// solver of a patch's many variables begins at `iterative.start` (stacked as
/// FacetWeights::weights; empty: at zero), e.g. the alternation's last
/// weights, from which the next round's solution is a short way, and stops at
/// `iterative.tolerance`.
FacetWeights solve_facet_weights(const WeightNormalEquations& equations, int terms,
                                 const IterativeWeightsOptions& iterative = {});

/// The same equations with every facet's weights equal (one BRDF on the
/// whole patch): for w_f = v on all facets, w' G w = v' (sum_fg G_fg) v and
/// w' r = v' sum_f r_f, so the equations of `terms` variables.
WeightNormalEquations shared_facet_equations(const WeightNormalEquations& equations, int terms);

/// The core relative error of stacked `weights` (as FacetWeights holds them).
double weights_error(const WeightNormalEquations& equations, const Eigen::VectorXd& weights);

}  // namespace biscale::mapping
