#pragma once
// Non-negative least squares in Gram form, and the bounded weights of a
// basis mixture (w >= 0, sum w <= 1; paper Sec. 3).
//
// Both minimize q(w) = 1/2 w' G w - r' w, which is ||A w - b||^2 / 2 up to a
// constant for G = A'A, r = A'b: callers that solve many problems with one
// matrix A form G once.
#include <Eigen/Core>

namespace biscale {

/// Lawson-Hanson active-set NNLS: argmin q(w) subject to w >= 0. G must be
/// symmetric positive semi-definite; the solution is exact up to round-off.
Eigen::VectorXd nnls(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs);

/// argmin q(w) subject to w >= 0 and sum(w) <= 1. When the NNLS solution
/// breaks the sum the optimum lies on sum(w) = 1 (q is convex), where the
/// same active-set method runs with the sum as an equality constraint.
Eigen::VectorXd bounded_weights(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs);

}  // namespace biscale
