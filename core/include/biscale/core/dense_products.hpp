#pragma once
// The dense products that assemble normal equations (A'A and A'B over many
// rows) and that iterative solvers repeat on them (A x), by BLIS: it picks
// its kernels for the CPU it runs on (wide vectors, fused multiply-add) while
// biscale itself is built for any x86-64, and its sums do not depend on the
// calling thread or on where the data lie in memory, so that results stay
// the same on any thread count.
#include <Eigen/Core>
#include <string>

namespace biscale {

/// gram += a' a, written to gram's lower triangle only (its upper one is left
/// as it was). gram must be a.cols() square.
void add_gram_lower(const Eigen::Ref<const Eigen::MatrixXd>& a, Eigen::Ref<Eigen::MatrixXd> gram);

/// c += a' b. a and b must have the same rows, c be a.cols() x b.cols().
void add_transposed_product(const Eigen::Ref<const Eigen::MatrixXd>& a, const Eigen::Ref<const Eigen::MatrixXd>& b,
                            Eigen::Ref<Eigen::MatrixXd> c);

/// The name of the BLIS kernel set the products run on (e.g. "skx",
/// "haswell"; "generic": its reference kernels), for reports.
std::string dense_kernels();

/// y = a x. y must have a.rows() entries, x a.cols(), and must not alias.
void multiply(const Eigen::Ref<const Eigen::MatrixXd>& a, const Eigen::Ref<const Eigen::VectorXd>& x,
              Eigen::Ref<Eigen::VectorXd> y);

}  // namespace biscale
