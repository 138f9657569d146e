#include "biscale/core/nnls.hpp"

#include <Eigen/Dense>
#include <cassert>
#include <vector>

namespace biscale {
namespace {

// Lawson-Hanson's active-set method, optionally on the face sum(w) = 1 of
// the simplex: there the passive set's equality-constrained optimum comes
// from the KKT system [G 1; 1' 0] [z; mu] = [r; 1], and a bound becomes
// worth freeing when r_i - (G w)_i - mu > 0.
Eigen::VectorXd active_set(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs, bool on_face) {
  const Eigen::Index n = rhs.size();
  assert(gram.rows() == n && gram.cols() == n && n > 0);
  const double tol = 1e-12 * (gram.cwiseAbs().maxCoeff() + rhs.cwiseAbs().maxCoeff());
  std::vector<bool> passive(std::size_t(n), false);
  double mu = 0.0;
  const auto solve_passive = [&](Eigen::VectorXd& z, double& multiplier) {
    std::vector<Eigen::Index> idx;
    for (Eigen::Index i = 0; i < n; ++i)
      if (passive[std::size_t(i)]) idx.push_back(i);
    const Eigen::Index m = Eigen::Index(idx.size()), k = m + (on_face ? 1 : 0);
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(k, k);
    Eigen::VectorXd b(k);
    for (Eigen::Index p = 0; p < m; ++p) {
      b[p] = rhs[idx[std::size_t(p)]];
      for (Eigen::Index q = 0; q < m; ++q) a(p, q) = gram(idx[std::size_t(p)], idx[std::size_t(q)]);
      if (on_face) a(p, m) = a(m, p) = 1.0;
    }
    if (on_face) b[m] = 1.0;
    // Pivoted QR: the KKT matrix is indefinite, and G may be singular.
    const Eigen::VectorXd s = a.colPivHouseholderQr().solve(b);
    z.setZero(n);
    for (Eigen::Index p = 0; p < m; ++p) z[idx[std::size_t(p)]] = s[p];
    multiplier = on_face ? s[m] : 0.0;
  };
  Eigen::VectorXd w = Eigen::VectorXd::Zero(n), z;
  if (on_face) {  // start at the best vertex of the face
    Eigen::Index j = 0;
    (0.5 * gram.diagonal() - rhs).minCoeff(&j);
    passive[std::size_t(j)] = true;
    solve_passive(w, mu);
  }
  for (int outer = 0; outer < 3 * int(n) + 10; ++outer) {
    const Eigen::VectorXd grad = rhs - gram * w - Eigen::VectorXd::Constant(n, mu);
    Eigen::Index best = -1;
    double best_grad = tol;
    for (Eigen::Index i = 0; i < n; ++i)
      if (!passive[std::size_t(i)] && grad[i] > best_grad) best = i, best_grad = grad[i];
    if (best < 0) break;
    passive[std::size_t(best)] = true;
    double mu_z = 0.0;
    for (int inner = 0; inner <= int(n); ++inner) {
      solve_passive(z, mu_z);
      double step = 1.0;
      bool feasible = true;
      for (Eigen::Index i = 0; i < n; ++i)
        if (passive[std::size_t(i)] && z[i] <= 0.0) {
          feasible = false;
          if (w[i] - z[i] > 0.0) step = std::min(step, w[i] / (w[i] - z[i]));
        }
      if (feasible) break;
      w += step * (z - w);
      for (Eigen::Index i = 0; i < n; ++i)
        if (passive[std::size_t(i)] && w[i] <= 1e-15) passive[std::size_t(i)] = false, w[i] = 0.0;
    }
    for (Eigen::Index i = 0; i < n; ++i) w[i] = passive[std::size_t(i)] ? std::max(z[i], 0.0) : 0.0;
    mu = mu_z;
  }
  return w;
}

}  // namespace

Eigen::VectorXd nnls(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs) { return active_set(gram, rhs, false); }

Eigen::VectorXd bounded_weights(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs) {
  const Eigen::VectorXd w = nnls(gram, rhs);
  if (w.sum() <= 1.0) return w;
  Eigen::VectorXd face = active_set(gram, rhs, true);
  return face / std::max(1.0, face.sum());
}

}  // namespace biscale
