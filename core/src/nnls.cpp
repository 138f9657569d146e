#include "biscale/core/nnls.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "biscale/core/check.hpp"
#include "biscale/core/dense_products.hpp"
#include "biscale/core/error.hpp"

namespace biscale {
namespace {

// Lawson-Hanson's active-set method with some groups (consecutive blocks of
// `group` variables) held on the face sum = 1: there the passive set's
// equality-constrained optimum comes from the KKT system
// [G E'; E 0] [z; mu] = [r; 1] (E: one row per held group), and a bound
// becomes worth freeing when r_i - (G w)_i - mu_g(i) > 0. `mu` returns the
// held groups' multipliers (0 for the others).
Eigen::VectorXd active_set(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs, Eigen::Index group,
                           const std::vector<bool>& held, Eigen::VectorXd& mu) {
  const Eigen::Index n = rhs.size(), groups = n / group;
  BISCALE_CHECK_GT(n, 0);
  BISCALE_CHECK_EQ(gram.rows(), n);
  BISCALE_CHECK_EQ(gram.cols(), n);
  BISCALE_CHECK_EQ(groups * group, n);
  const double tol = 1e-12 * (gram.cwiseAbs().maxCoeff() + rhs.cwiseAbs().maxCoeff());
  std::vector<bool> passive(std::size_t(n), false);
  std::vector<Eigen::Index> faces;
  for (Eigen::Index g = 0; g < groups; ++g)
    if (held[std::size_t(g)]) faces.push_back(g);
  mu = Eigen::VectorXd::Zero(groups);
  const auto solve_passive = [&](Eigen::VectorXd& z, Eigen::VectorXd& multipliers) {
    std::vector<Eigen::Index> idx;
    for (Eigen::Index i = 0; i < n; ++i)
      if (passive[std::size_t(i)]) idx.push_back(i);
    const Eigen::Index m = Eigen::Index(idx.size()), f = Eigen::Index(faces.size());
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(m + f, m + f);
    Eigen::VectorXd b(m + f);
    for (Eigen::Index p = 0; p < m; ++p) {
      b[p] = rhs[idx[std::size_t(p)]];
      for (Eigen::Index q = 0; q < m; ++q) a(p, q) = gram(idx[std::size_t(p)], idx[std::size_t(q)]);
      for (Eigen::Index k = 0; k < f; ++k)
        if (idx[std::size_t(p)] / group == faces[std::size_t(k)]) a(p, m + k) = a(m + k, p) = 1.0;
    }
    b.tail(f).setOnes();
    // Pivoted QR: the KKT matrix is indefinite, and G may be singular.
    const Eigen::VectorXd s = a.colPivHouseholderQr().solve(b);
    z.setZero(n);
    for (Eigen::Index p = 0; p < m; ++p) z[idx[std::size_t(p)]] = s[p];
    multipliers.setZero(groups);
    for (Eigen::Index k = 0; k < f; ++k) multipliers[faces[std::size_t(k)]] = s[m + k];
  };
  Eigen::VectorXd w = Eigen::VectorXd::Zero(n), z, mu_z;
  if (!faces.empty()) {  // start each held group at its best vertex
    for (Eigen::Index g : faces) {
      Eigen::Index j = 0;
      (0.5 * gram.diagonal().segment(g * group, group) - rhs.segment(g * group, group)).minCoeff(&j);
      passive[std::size_t(g * group + j)] = true;
    }
    solve_passive(w, mu);
  }
  for (int outer = 0; outer < 3 * int(n) + 10; ++outer) {
    Eigen::VectorXd grad = rhs - gram * w;
    for (Eigen::Index i = 0; i < n; ++i) grad[i] -= mu[i / group];
    Eigen::Index best = -1;
    double best_grad = tol;
    for (Eigen::Index i = 0; i < n; ++i)
      if (!passive[std::size_t(i)] && grad[i] > best_grad) {
        best = i;
        best_grad = grad[i];
      }
    if (best < 0) break;
    passive[std::size_t(best)] = true;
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

// Euclidean projection onto {w >= 0, sum w <= 1}: clip, and when the sum
// still exceeds 1, project onto the simplex (sort-based threshold). `v` is
// scratch, kept by the caller across its many projections.
void project_onto_capped_simplex(Eigen::Ref<Eigen::VectorXd> w, std::vector<double>& v) {
  w = w.cwiseMax(0.0);
  if (w.sum() <= 1.0) return;
  v.assign(w.data(), w.data() + w.size());
  std::sort(v.begin(), v.end(), std::greater<>());
  double sum = 0.0, theta = 0.0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    sum += v[k];
    const double t = (sum - 1.0) / double(k + 1);
    if (v[k] - t > 0.0) theta = t;
  }
  w = (w.array() - theta).cwiseMax(0.0);
}

}  // namespace

double largest_eigenvalue(const Eigen::MatrixXd& gram) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(gram, Eigen::EigenvaluesOnly)
      .eigenvalues()
      .cwiseAbs()
      .maxCoeff();
}

void IterativeWeightsOptions::validate() const {
  if (!(tolerance > 0.0 && std::isfinite(tolerance)))
    throw Error("IterativeWeightsOptions: tolerance must be positive and finite, not " + std::to_string(tolerance));
  if (max_iterations < 1)
    throw Error("IterativeWeightsOptions: max_iterations must be at least 1, not " + std::to_string(max_iterations));
  if (!(lipschitz >= 0.0 && std::isfinite(lipschitz)))
    throw Error("IterativeWeightsOptions: lipschitz must be 0 (computed) or positive and finite, not " +
                std::to_string(lipschitz));
}

Eigen::VectorXd bounded_weights_iterative(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs, Eigen::Index group,
                                          const IterativeWeightsOptions& options) {
  options.validate();
  const Eigen::Index n = rhs.size();
  if (group <= 0) group = n;
  if (n % group != 0 || gram.rows() != n || gram.cols() != n ||
      (options.start.size() != 0 && options.start.size() != n))
    throw Error("bounded weights: a Gram of " + std::to_string(gram.rows()) + " x " + std::to_string(gram.cols()) +
                ", " + std::to_string(n) + " right-hand sides, blocks of " + std::to_string(group) + ", a start of " +
                std::to_string(options.start.size()) + " do not fit together");
  const double lipschitz = options.lipschitz > 0.0 ? options.lipschitz : largest_eigenvalue(gram);
  if (!(lipschitz > 0.0)) return Eigen::VectorXd::Zero(n);
  std::vector<double> scratch;
  const auto project = [&](Eigen::VectorXd& w) {
    for (Eigen::Index g = 0; g < n / group; ++g) project_onto_capped_simplex(w.segment(g * group, group), scratch);
  };
  // FISTA (Beck & Teboulle 2009) with adaptive restart (O'Donoghue & Candes
  // 2015). The extrapolated point is linear in two iterates, so is its image
  // under G: one product with G per iteration serves gradient and objective.
  // That product is nearly all of the time, hence BLIS's kernels for it.
  Eigen::VectorXd w = options.start.size() == n ? options.start : Eigen::VectorXd::Zero(n);
  project(w);
  Eigen::VectorXd gw(n), next(n), g_next(n);
  multiply(gram, w, gw);
  Eigen::VectorXd y = w, gy = gw;
  double t = 1.0, q = 0.5 * w.dot(gw) - rhs.dot(w);
  for (int k = 0; k < options.max_iterations; ++k) {
    next = y - (gy - rhs) / lipschitz;
    project(next);
    multiply(gram, next, g_next);
    const double q_next = 0.5 * next.dot(g_next) - rhs.dot(next);
    if (q_next > q) {  // momentum overshot: restart from the last iterate
      t = 1.0;
      y = w;
      gy = gw;
      continue;
    }
    const double t_next = 0.5 * (1.0 + std::sqrt(1.0 + 4.0 * t * t)), beta = (t - 1.0) / t_next;
    y = next + beta * (next - w);
    gy = g_next + beta * (g_next - gw);
    const bool done = q - q_next <= options.tolerance * (std::abs(q_next) + 1e-300);
    w.swap(next);
    gw.swap(g_next);
    t = t_next;
    q = q_next;
    if (done && k > 10) break;
  }
  return w;
}

SharedGram::SharedGram(Eigen::MatrixXd gram) : gram_(std::move(gram)) {
  if (gram_.rows() == 0 || gram_.rows() != gram_.cols())
    throw Error("shared Gram: a Gram of " + std::to_string(gram_.rows()) + " x " + std::to_string(gram_.cols()) +
                " is not square and non-empty");
  lipschitz_ = largest_eigenvalue(gram_);
  // A penalty well inside the spectrum: larger ones crawl like FISTA's step,
  // smaller ones leave the split's two copies far apart.
  rho_ = 1e-3 * lipschitz_;
  const Eigen::Index n = gram_.rows();
  if (rho_ > 0.0) step_ = (gram_ + rho_ * Eigen::MatrixXd::Identity(n, n)).llt().solve(Eigen::MatrixXd::Identity(n, n));
}

Eigen::VectorXd SharedGram::bounded_weights(const Eigen::VectorXd& rhs, Eigen::Index group,
                                            const IterativeWeightsOptions& options, int admm_iterations) const {
  options.validate();
  const Eigen::Index n = gram_.rows();
  if (group <= 0) group = n;
  if (rhs.size() != n || n % group != 0 || (options.start.size() != 0 && options.start.size() != n) ||
      admm_iterations < 0)
    throw Error("bounded weights: a shared Gram of " + std::to_string(n) + " variables, " + std::to_string(rhs.size()) +
                " right-hand sides, blocks of " + std::to_string(group) + ", a start of " +
                std::to_string(options.start.size()) + ", " + std::to_string(admm_iterations) +
                " ADMM iterations do not fit together");
  if (!(lipschitz_ > 0.0)) return Eigen::VectorXd::Zero(n);
  std::vector<double> scratch;
  // z: the feasible copy; u: the scaled dual, from zero.
  Eigen::VectorXd z = options.start.size() == n ? options.start : Eigen::VectorXd::Zero(n);
  for (Eigen::Index g = 0; g < n / group; ++g) project_onto_capped_simplex(z.segment(g * group, group), scratch);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(n), v(n), w(n);
  constexpr double kRelaxation = 1.6;
  for (int k = 0; k < admm_iterations; ++k) {
    v = rhs + rho_ * (z - u);
    multiply(step_, v, w);
    w = kRelaxation * w + (1.0 - kRelaxation) * z;  // over-relaxed
    v = w + u;
    for (Eigen::Index g = 0; g < n / group; ++g) project_onto_capped_simplex(v.segment(g * group, group), scratch);
    u += w - v;
    z.swap(v);
  }
  IterativeWeightsOptions finish = options;
  finish.start = std::move(z);
  finish.lipschitz = lipschitz_;
  return bounded_weights_iterative(gram_, rhs, group, finish);
}

Eigen::VectorXd nnls(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs) {
  Eigen::VectorXd mu;
  return active_set(gram, rhs, rhs.size(), {false}, mu);
}

Eigen::VectorXd bounded_weights(const Eigen::MatrixXd& gram, const Eigen::VectorXd& rhs, Eigen::Index group,
                                const IterativeWeightsOptions& iterative) {
  const Eigen::Index n = rhs.size();
  if (group <= 0) group = n;
  if (n > kExactBoundedWeightsLimit) return bounded_weights_iterative(gram, rhs, group, iterative);
  BISCALE_CHECK_EQ(n % group, 0);
  const Eigen::Index groups = n / group;
  const double tol = 1e-12 * (gram.cwiseAbs().maxCoeff() + rhs.cwiseAbs().maxCoeff());
  // Which sums sit at 1: hold the groups that break their bound, release
  // those whose multiplier says the bound does not bind, until neither.
  std::vector<bool> held(std::size_t(groups), false);
  Eigen::VectorXd w, mu;
  for (int round = 0; round < 2 * int(groups) + 5; ++round) {
    w = active_set(gram, rhs, group, held, mu);
    bool changed = false;
    for (Eigen::Index g = 0; g < groups; ++g)
      if (!held[std::size_t(g)] && w.segment(g * group, group).sum() > 1.0 + 1e-12)
        held[std::size_t(g)] = changed = true;
    if (!changed) {
      Eigen::Index release = -1;
      for (Eigen::Index g = 0; g < groups; ++g)
        if (held[std::size_t(g)] && mu[g] < -tol && (release < 0 || mu[g] < mu[release])) release = g;
      if (release >= 0) {
        held[std::size_t(release)] = false;
        changed = true;
      }
    }
    if (!changed) break;
  }
  for (Eigen::Index g = 0; g < groups; ++g) {
    const double s = w.segment(g * group, group).sum();
    if (s > 1.0) w.segment(g * group, group) /= s;
  }
  return w;
}

}  // namespace biscale
