#pragma once
// Non-negative least squares in Gram form, and the bounded weights of a
// basis mixture (w >= 0, sum w <= 1; paper Sec. 3).
//
// Both minimize q(w) = 1/2 w' G w - r' w, which is ||A w - b||^2 / 2 up to a
// constant for G = A'A, r = A'b: callers that solve many problems with one
// matrix A form G once.
#include <Eigen/Core>
#include <cstddef>

namespace biscale {

/// Lawson-Hanson active-set NNLS: argmin q(w) subject to w >= 0. G must be
/// symmetric positive semi-definite; the solution is exact up to round-off.
Eigen::VectorXd nnls(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs);

struct IterativeWeightsOptions {
  double tolerance = 1e-12;  ///< stop when an iteration lowers q by less than this fraction of |q|
  int max_iterations = 20000;
  /// Where to start (projected onto the bounds first); empty: at zero. Many
  /// problems that share a Gram and have nearby solutions converge in a
  /// fraction of the iterations from each other's solution.
  Eigen::VectorXd start;
  /// The largest eigenvalue of `gram` when the caller knows it (shared by
  /// every problem of one Gram); 0: computed here.
  double lipschitz = 0.0;
  /// Throws biscale::Error naming the field: a tolerance that is not
  /// positive and finite, fewer than one iteration, a negative or non-finite
  /// Lipschitz constant.
  void validate() const;
};

/// argmin q(w) subject to w >= 0 and, for each consecutive block of `group`
/// variables (all of them when group <= 0), sum <= 1: the basis weights of
/// one BRDF, or of every facet of a patch at once (paper Eq. 6). The same
/// active-set method holds the blocks whose bound binds on sum = 1 as
/// equality constraints (their KKT multipliers say which).
/// Up to kExactBoundedWeightsLimit variables the solution is exact; above it
/// (a patch's facets: each held block restarts the active set, an O(n^3)
/// solve per step) bounded_weights_iterative solves the same problem with
/// `iterative`'s start and tolerance.
Eigen::VectorXd bounded_weights(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs, Eigen::Index group = 0,
                                const IterativeWeightsOptions& iterative = {});
inline constexpr Eigen::Index kExactBoundedWeightsLimit = 64;

/// The problem of bounded_weights by accelerated projected gradient (FISTA
/// with adaptive restart; each block projected exactly onto w >= 0, sum <= 1).
Eigen::VectorXd bounded_weights_iterative(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs, Eigen::Index group,
                                          const IterativeWeightsOptions& options = {});

/// The largest eigenvalue of a symmetric positive semi-definite matrix.
double largest_eigenvalue(const Eigen::MatrixXd& gram);

/// ADMM iterations before FISTA finishes a SharedGram solve: enough that the
/// finish is short from a neighbour's start.
inline constexpr int kAdmmIterations = 200;

/// One Gram shared by many problems of bounded_weights_iterative (the members
/// of a cluster on its heights): its largest eigenvalue, and the step of ADMM
/// on the split w = z, (G + rho I)^-1, factored once. A patch's Gram has
/// eigenvalues over many decades, where FISTA spends its iterations on the
/// small ones; ADMM's factored step takes them all at once.
class SharedGram {
 public:
  /// gram: symmetric positive semi-definite, not empty.
  explicit SharedGram(Eigen::MatrixXd gram);

  /// The problem of bounded_weights_iterative on this Gram: over-relaxed ADMM
  /// (Boyd et al. 2011, Sec. 3.4.3) from options.start for `admm_iterations`,
  /// then FISTA from its point to options.tolerance, so that the result meets
  /// bounded_weights_iterative's own stopping rule.
  Eigen::VectorXd bounded_weights(const Eigen::VectorXd& rhs, Eigen::Index group,
                                  const IterativeWeightsOptions& options = {},
                                  int admm_iterations = kAdmmIterations) const;

  const Eigen::MatrixXd& gram() const { return gram_; }
  double lipschitz() const { return lipschitz_; }
  /// Bytes a SharedGram of n variables holds, for memory estimates.
  static std::size_t bytes_for(Eigen::Index n) { return 2 * sizeof(double) * std::size_t(n) * std::size_t(n); }

 private:
  Eigen::MatrixXd gram_, step_;
  double lipschitz_ = 0.0, rho_ = 0.0;
};

}  // namespace biscale
