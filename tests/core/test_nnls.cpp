#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

#include "../common/test_util.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"

namespace biscale {
namespace {

double objective(const Eigen::MatrixXd& g, const Eigen::VectorXd& r, const Eigen::VectorXd& w) {
  return 0.5 * w.dot(g * w) - r.dot(w);
}

// The reference: every face of the feasible polytope, its stationary point,
// the best feasible one (exact for a convex QP, and exponential in n).
Eigen::VectorXd brute_force(const Eigen::MatrixXd& g, const Eigen::VectorXd& r, bool sum_bound) {
  const int n = int(r.size());
  Eigen::VectorXd best = Eigen::VectorXd::Zero(n);
  double best_q = 0.0;
  for (int mask = 1; mask < (1 << n); ++mask)
    for (int on_sum = 0; on_sum <= int(sum_bound); ++on_sum) {
      std::vector<int> idx;
      for (int i = 0; i < n; ++i)
        if (mask & (1 << i)) idx.push_back(i);
      const int m = int(idx.size());
      Eigen::MatrixXd k = Eigen::MatrixXd::Zero(m + on_sum, m + on_sum);
      Eigen::VectorXd b(m + on_sum);
      for (int a = 0; a < m; ++a) {
        b[a] = r[idx[a]];
        for (int c = 0; c < m; ++c) k(a, c) = g(idx[a], idx[c]);
        if (on_sum) k(a, m) = k(m, a) = 1.0;
      }
      if (on_sum) b[m] = 1.0;
      const Eigen::VectorXd s = k.fullPivLu().solve(b);
      Eigen::VectorXd w = Eigen::VectorXd::Zero(n);
      for (int a = 0; a < m; ++a) w[idx[a]] = s[a];
      if (w.minCoeff() < -1e-12 || (sum_bound && w.sum() > 1 + 1e-12)) continue;
      if (const double q = objective(g, r, w); q < best_q) {
        best_q = q;
        best = w;
      }
    }
  return best;
}

TEST(Nnls, MatchesTheExhaustiveSolutionOnRandomProblems) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  double worst = 0.0, worst_bounded = 0.0;
  int sum_active = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 2 + trial % 6, rows = trial % 3 == 0 ? n - 1 : 3 * n;  // some rank-deficient
    Eigen::MatrixXd a(rows, n);
    Eigen::VectorXd b(rows);
    for (int i = 0; i < rows; ++i) {
      b[i] = normal(rng) + 0.5;
      for (int j = 0; j < n; ++j) a(i, j) = std::abs(normal(rng)) * (trial % 2 ? 1.0 : 0.2);
    }
    const Eigen::MatrixXd g = a.transpose() * a;
    const Eigen::VectorXd r = a.transpose() * b;
    const Eigen::VectorXd w = nnls(g, r), ref = brute_force(g, r, false);
    EXPECT_GE(w.minCoeff(), 0.0);
    worst = std::max(worst, objective(g, r, w) - objective(g, r, ref));
    const Eigen::VectorXd wb = bounded_weights(g, r), refb = brute_force(g, r, true);
    EXPECT_GE(wb.minCoeff(), 0.0);
    EXPECT_LE(wb.sum(), 1.0 + 1e-12);
    sum_active += refb.sum() > 1 - 1e-9;
    worst_bounded = std::max(worst_bounded, objective(g, r, wb) - objective(g, r, refb));
  }
  std::printf("nnls: worst objective excess %.2e (free), %.2e (sum <= 1, active in %d of 300)\n", worst, worst_bounded,
              sum_active);
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(worst_bounded, 1e-6);
  EXPECT_GT(sum_active, 30);
}

// Blocks of `group` variables each with sum <= 1: every passive set and
// every choice of held blocks, the best feasible stationary point.
Eigen::VectorXd brute_force_grouped(const Eigen::MatrixXd& g, const Eigen::VectorXd& r, int group) {
  const int n = int(r.size()), groups = n / group;
  Eigen::VectorXd best = Eigen::VectorXd::Zero(n);
  double best_q = 0.0;
  for (int mask = 1; mask < (1 << n); ++mask)
    for (int faces = 0; faces < (1 << groups); ++faces) {
      std::vector<int> idx, held;
      for (int i = 0; i < n; ++i)
        if (mask & (1 << i)) idx.push_back(i);
      for (int k = 0; k < groups; ++k)
        if (faces & (1 << k)) held.push_back(k);
      const int m = int(idx.size()), f = int(held.size());
      Eigen::MatrixXd k = Eigen::MatrixXd::Zero(m + f, m + f);
      Eigen::VectorXd b = Eigen::VectorXd::Ones(m + f);
      for (int a = 0; a < m; ++a) {
        b[a] = r[idx[a]];
        for (int c = 0; c < m; ++c) k(a, c) = g(idx[a], idx[c]);
        for (int h = 0; h < f; ++h)
          if (idx[a] / group == held[h]) k(a, m + h) = k(m + h, a) = 1.0;
      }
      Eigen::FullPivLU<Eigen::MatrixXd> lu(k);
      if (lu.rank() < m + f) continue;
      const Eigen::VectorXd s = lu.solve(b);
      Eigen::VectorXd w = Eigen::VectorXd::Zero(n);
      for (int a = 0; a < m; ++a) w[idx[a]] = s[a];
      bool ok = w.minCoeff() >= -1e-12;
      for (int q = 0; q < groups && ok; ++q) ok = w.segment(q * group, group).sum() <= 1 + 1e-12;
      if (ok && objective(g, r, w) < best_q) {
        best_q = objective(g, r, w);
        best = w;
      }
    }
  return best;
}

TEST(Nnls, GroupedBoundsMatchTheExhaustiveSolution) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  double worst = 0.0;
  int binding = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int group = 2 + trial % 2, groups = 2 + (trial / 2) % 2, n = group * groups, rows = 2 * n;
    Eigen::MatrixXd a(rows, n);
    Eigen::VectorXd b(rows);
    for (int i = 0; i < rows; ++i) {
      b[i] = normal(rng) + 1.0;
      for (int j = 0; j < n; ++j) a(i, j) = std::abs(normal(rng)) * 0.4;
    }
    const Eigen::MatrixXd g = a.transpose() * a;
    const Eigen::VectorXd r = a.transpose() * b;
    const Eigen::VectorXd w = bounded_weights(g, r, group), ref = brute_force_grouped(g, r, group);
    EXPECT_GE(w.minCoeff(), 0.0);
    for (int q = 0; q < groups; ++q) {
      EXPECT_LE(w.segment(q * group, group).sum(), 1.0 + 1e-12);
      binding += ref.segment(q * group, group).sum() > 1 - 1e-9;
    }
    worst = std::max(worst, objective(g, r, w) - objective(g, r, ref));
  }
  std::printf("grouped bounds: worst objective excess %.2e (%d binding group bounds)\n", worst, binding);
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(binding, 50);
}

// The iterative solver (used above kExactBoundedWeightsLimit variables)
// against the exact active set, on problems both can take: 10 blocks of 6,
// like 10 facets' basis weights, many blocks binding; from zero, and from a
// nearby problem's solution (the mapping's alternation warm-starts so).
TEST(Nnls, IterativeBoundedWeightsMatchTheExactSolution) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> normal;
  double worst = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    const int group = 6, n = 60, rows = 3 * n;
    Eigen::MatrixXd a(rows, n);
    Eigen::VectorXd b(rows);
    for (int i = 0; i < rows; ++i) {
      b[i] = 2.0 * (normal(rng) + 1.0);
      for (int j = 0; j < n; ++j) a(i, j) = std::abs(normal(rng)) * 0.3;
    }
    const Eigen::MatrixXd g = a.transpose() * a;
    const Eigen::VectorXd r = a.transpose() * b;
    const Eigen::VectorXd exact = bounded_weights(g, r, group);
    IterativeWeightsOptions warm;
    warm.start = bounded_weights(g, 1.1 * r, group);
    for (const Eigen::VectorXd& w :
         {bounded_weights_iterative(g, r, group), bounded_weights_iterative(g, r, group, warm)}) {
      EXPECT_GE(w.minCoeff(), 0.0);
      for (int q = 0; q < n / group; ++q) EXPECT_LE(w.segment(q * group, group).sum(), 1.0 + 1e-12);
      const double q_exact = objective(g, r, exact);
      worst = std::max(worst, (objective(g, r, w) - q_exact) / std::abs(q_exact));
    }
  }
  std::printf("iterative bounded weights: worst relative objective excess %.2e\n", worst);
  EXPECT_LT(worst, 1e-6);
}

// A shared Gram's solves (ADMM, then FISTA to the tolerance) reach the exact
// solution as bounded_weights_iterative does, from zero and from a nearby
// problem's solution, also on a Gram of low rank whose eigenvalues fall over
// many decades, as a patch's do (columns that nearly repeat one another).
TEST(SharedGram, BoundedWeightsMatchTheExactSolution) {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> normal;
  double worst = 0.0, worst_fista = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    const int group = 6, n = 60, rows = 3 * n;
    const bool low_rank = trial % 2 == 1;
    Eigen::MatrixXd a(rows, n);
    Eigen::VectorXd b(rows);
    for (int i = 0; i < rows; ++i) {
      b[i] = 2.0 * (normal(rng) + 1.0);
      for (int j = 0; j < n; ++j) a(i, j) = std::abs(normal(rng)) * 0.3;
    }
    if (low_rank)  // every column near a mixture of the first 12, at scales 1e-1 to 1e-7
      for (int j = 12; j < n; ++j)
        a.col(j) =
            a.leftCols(12) * Eigen::VectorXd::Random(12).cwiseAbs() / 6.0 + std::pow(10.0, -1.0 - (j % 7)) * a.col(j);
    const Eigen::MatrixXd g = a.transpose() * a;
    const Eigen::VectorXd r = a.transpose() * b;
    const Eigen::VectorXd exact = bounded_weights(g, r, group);
    const SharedGram shared(g);
    EXPECT_EQ(shared.gram(), g);
    EXPECT_NEAR(shared.lipschitz(), largest_eigenvalue(g), 1e-12 * shared.lipschitz());
    IterativeWeightsOptions warm;
    warm.start = bounded_weights(g, 1.1 * r, group);
    const double q_exact = objective(g, r, exact);
    for (const IterativeWeightsOptions& options : {IterativeWeightsOptions{}, warm}) {
      const Eigen::VectorXd w = shared.bounded_weights(r, group, options);
      EXPECT_GE(w.minCoeff(), 0.0);
      for (int q = 0; q < n / group; ++q) EXPECT_LE(w.segment(q * group, group).sum(), 1.0 + 1e-12);
      worst = std::max(worst, (objective(g, r, w) - q_exact) / std::abs(q_exact));
      worst_fista = std::max(worst_fista, (objective(g, r, bounded_weights_iterative(g, r, group, options)) - q_exact) /
                                              std::abs(q_exact));
    }
  }
  std::printf("shared Gram bounded weights: worst relative objective excess %.2e (FISTA alone %.2e)\n", worst,
              worst_fista);
  EXPECT_LT(worst, 1e-6);
}

TEST(SharedGram, RefusesProblemsThatDoNotFit) {
  EXPECT_THROW(SharedGram(Eigen::MatrixXd(0, 0)), Error);
  EXPECT_THROW(SharedGram(Eigen::MatrixXd::Identity(3, 4)), Error);
  const SharedGram shared(Eigen::MatrixXd::Identity(4, 4));
  EXPECT_THROW(shared.bounded_weights(Eigen::VectorXd::Ones(3), 2), Error);
  EXPECT_THROW(shared.bounded_weights(Eigen::VectorXd::Ones(4), 3), Error);
  IterativeWeightsOptions start;
  start.start = Eigen::VectorXd::Zero(5);
  EXPECT_THROW(shared.bounded_weights(Eigen::VectorXd::Ones(4), 2, start), Error);
  EXPECT_THROW(shared.bounded_weights(Eigen::VectorXd::Ones(4), 2, {}, -1), Error);
  // A zero Gram has no curvature to follow: zero weights, as the iterative solve gives.
  EXPECT_EQ(SharedGram(Eigen::MatrixXd::Zero(4, 4)).bounded_weights(Eigen::VectorXd::Ones(4), 2),
            Eigen::VectorXd::Zero(4));
  // Identity Gram, sums bounded per pair: the projection of the right-hand side.
  const Eigen::VectorXd w = shared.bounded_weights((Eigen::VectorXd(4) << 0.2, 0.3, 2.0, 0.0).finished(), 2);
  EXPECT_LT((w - (Eigen::VectorXd(4) << 0.2, 0.3, 1.0, 0.0).finished()).norm(), 1e-9);
}

TEST(Nnls, RecoversAnExactNonNegativeMixture) {
  Eigen::MatrixXd a(5, 3);
  a << 1, 0, 2, 0, 1, 1, 3, 1, 0, 0, 0, 1, 1, 1, 1;
  const Eigen::Vector3d truth(0.2, 0.0, 0.5);
  const Eigen::VectorXd w = bounded_weights(a.transpose() * a, a.transpose() * (a * truth));
  EXPECT_LT((w - truth).norm(), 1e-10);
}

TEST(BoundedWeightsIterative, OptionsAreValidatedByField) {
  EXPECT_NO_THROW(IterativeWeightsOptions{}.validate());
  const auto error = [](auto edit) {
    IterativeWeightsOptions o;
    edit(o);
    return test::error_of([&] { o.validate(); });
  };
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "tolerance must be positive", error([](auto& o) { o.tolerance = 0.0; }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "max_iterations must be at least 1, not 0",
                      error([](auto& o) { o.max_iterations = 0; }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "lipschitz", error([](auto& o) { o.lipschitz = -1.0; }));
  // The solver's entry point checks them.
  const Eigen::MatrixXd gram = Eigen::MatrixXd::Identity(2, 2);
  const Eigen::VectorXd rhs = Eigen::VectorXd::Ones(2);
  IterativeWeightsOptions bad;
  bad.max_iterations = -3;
  EXPECT_THROW(bounded_weights_iterative(gram, rhs, 2, bad), Error);
}

}  // namespace
}  // namespace biscale
