#pragma once
// The ink basis (paper Sec. 3): N_m isotropic Cook-Torrance BRDFs rho_m and,
// for every measured ink combination c, weights W_c (w >= 0, sum w <= 1)
// with rho_c ~ sum_m w_m rho_m under the core relative error.
//
// Fitted in the manner of Lawrence et al. 2006: alternating constrained least
// squares (ACLS) on the tabulated BRDFs, from several random starts; a
// Cook-Torrance fit of each tabulated basis (Ceres); then alternately the
// weights (bounded NNLS) and all basis parameters jointly (Levenberg-Marquardt
// on normal equations assembled from the per-term structure) until the error
// stops falling.
//
// N_m may be chosen from the data (BasisSizeRule): the smallest size is
// fitted so, then each next size starts from the one before plus one term
// (the Cook-Torrance fit of the combination that size fits worst) and is
// refined the same way, so that every size's error is at most the last's.
//
// The tabulation domain is AngularDomain::isotropic_reduction(grid): for
// these isotropic BRDFs its relative errors equal those of the full grid
// (the paper's 10 x 40 x 10 x 40 by default) exactly.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/brdf_models.hpp"
#include "biscale/core/progress.hpp"

namespace biscale::gamut {

/// How --terms auto chooses N_m: sizes min_terms, min_terms + 1, ... are
/// fitted until one's mean error is at most `enough`, which is the choice;
/// when none up to max_terms is, the choice is the smallest size whose mean
/// error is within `within` of max_terms' (a smaller size than the first
/// within `enough` would have to be within `within` of the range's largest,
/// which growth stops short of).
struct BasisSizeRule {
  int min_terms = 4;
  int max_terms = 16;
  double within = 0.005;  ///< relative error, i.e. 0.5 points
  double enough = 0.02;
};

struct BasisFitOptions {
  int terms = 6;                           ///< N_m, unless size_rule chooses it
  std::optional<BasisSizeRule> size_rule;  ///< N_m from the data
  int restarts = 4;
  int acls_iterations = 300;
  int refine_rounds = 100;
  std::uint64_t seed = 1;
  ThetaPhiGrid grid = ThetaPhiGrid::paper();
  /// Over the random starts' ACLS iterations, then refinement rounds; called
  /// from worker threads, one call at a time.
  ProgressCallback progress;

  /// Throws biscale::Error naming the field and value that is out of range.
  void validate() const;
};

/// One fitted size of a size_rule fit.
struct BasisSizePoint {
  int terms = 0;
  double mean_error = 0.0, p95_error = 0.0, max_error = 0.0;
  double rms_error = 0.0;  ///< what the fit minimizes; never above the size before's
  int refine_rounds = 0;
};

struct BasisFitSummary {
  int combinations = 0;
  int best_restart = 0;     ///< the ACLS start that was refined
  double acls_error = 0.0;  ///< its rms relative error on the tabulated bases (infinite without ACLS starts)
  int refine_rounds = 0;    ///< rounds run
  std::string termination;  ///< why refinement stopped
  double mean_error = 0.0;  ///< over combinations, core relative error
  double p95_error = 0.0;
  double max_error = 0.0;
  std::vector<BasisSizePoint> size_curve;  ///< every size fitted, smallest first (size_rule only)
  std::string size_choice;                 ///< why this N_m (size_rule only)
};

struct BasisFit {
  std::vector<CookTorrance> basis;
  Eigen::MatrixXd weights;     ///< combinations x terms
  std::vector<double> errors;  ///< per combination
  BasisFitSummary summary;
};

/// The domain the measured BRDFs must be sampled on.
AngularDomain basis_fit_domain(const BasisFitOptions& options);

/// Throws biscale::Error for fewer combinations than terms (with a size
/// rule: than one; a range beyond the combinations is narrowed and the
/// choice says so), or samples not on basis_fit_domain(options).
BasisFit fit_brdf_basis(const std::vector<BrdfSamples>& measured, const BasisFitOptions& options);

/// The basis tabulated on `domain` (one column per term and channel block):
/// row (pair p, channel ch) = 3 p + ch.
Eigen::MatrixXd tabulate_basis(const std::vector<CookTorrance>& basis, const AngularDomain& domain);

/// G = B' D B of a tabulated basis under the domain's quadrature D: the inner
/// products of the cosine-weighted basis BRDFs; (w - v)' G (w - v) is the
/// squared metric distance between two mixtures.
Eigen::MatrixXd basis_gram(const Eigen::MatrixXd& tabulated, const AngularDomain& domain);

/// The bounded weights that best mix the tabulated basis into `samples`.
Eigen::VectorXd mixture_weights(const Eigen::MatrixXd& tabulated, const Eigen::MatrixXd& gram,
                                const BrdfSamples& samples, const AngularDomain& domain);

}  // namespace biscale::gamut
