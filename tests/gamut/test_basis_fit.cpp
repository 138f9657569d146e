#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <random>
#include <string>

#include "biscale/core/error.hpp"
#include "biscale/gamut/basis_fit.hpp"

namespace biscale::gamut {
namespace {

// Combinations generated exactly from a known 6-term basis, with weights
// w >= 0, sum <= 1: the fit must find a basis that reproduces them.
TEST(BasisFit, RecoversCombinationsOfAKnownBasis) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<CookTorrance> truth;
  for (int m = 0; m < 6; ++m)
    truth.push_back({Rgb(u(rng), u(rng), u(rng)) * 0.3, Rgb(0.3 + 0.7 * u(rng), 0.3 + 0.7 * u(rng), 0.5 + 0.5 * u(rng)),
                     0.03 + 0.06 * m * (0.5 + u(rng)), 0.3 + 0.7 * u(rng)});
  BasisFitOptions o;
  o.restarts = 1;
  const AngularDomain domain = basis_fit_domain(o);
  const Eigen::MatrixXd b = tabulate_basis(truth, domain);
  std::vector<BrdfSamples> combos;
  for (int c = 0; c < 300; ++c) {
    Eigen::VectorXd w(6);
    std::exponential_distribution<double> e(1.0);
    for (int m = 0; m < 6; ++m) w[m] = u(rng) < 0.4 && m != c % 6 ? 0.0 : e(rng);
    w /= w.sum() + e(rng) * 0.3 + 1e-9;
    if (c < 6) w = Eigen::VectorXd::Unit(6, c);  // the chart holds the pure inks
    const Eigen::VectorXd mix = b * w;
    combos.push_back(Eigen::Map<const BrdfSamples>(mix.data(), mix.size() / 3, 3));
  }
  const BasisFit fit = fit_brdf_basis(combos, o);
  std::printf("known basis: %d combinations, error mean %.3f%%, 95th %.3f%%, max %.3f%% (%s after %d rounds)\n",
              fit.summary.combinations, 100 * fit.summary.mean_error, 100 * fit.summary.p95_error,
              100 * fit.summary.max_error, fit.summary.termination.c_str(), fit.summary.refine_rounds);
  EXPECT_LE(fit.summary.max_error, 0.005);
  for (Eigen::Index c = 0; c < fit.weights.rows(); ++c) {
    EXPECT_GE(fit.weights.row(c).minCoeff(), 0.0);
    EXPECT_LE(fit.weights.row(c).sum(), 1.0 + 1e-9);
  }
}

// 40 combinations (the three pure inks first) of a known 3-term basis,
// sampled on the basis fit's domain for `o`.
std::vector<BrdfSamples> known_three_term_combinations(const BasisFitOptions& o) {
  const std::vector<CookTorrance> truth = {{Rgb(0.25, 0.05, 0.02), Rgb(0.9, 0.9, 0.9), 0.04, 0.9},
                                           {Rgb(0.02, 0.20, 0.05), Rgb(0.5, 0.6, 0.9), 0.15, 0.6},
                                           {Rgb(0.05, 0.05, 0.30), Rgb(0.8, 0.4, 0.3), 0.45, 0.4}};
  const Eigen::MatrixXd b = tabulate_basis(truth, basis_fit_domain(o));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<BrdfSamples> combos;
  for (int c = 0; c < 40; ++c) {
    Eigen::VectorXd w(3);
    for (int m = 0; m < 3; ++m) w[m] = u(rng);
    w /= w.sum() + 0.3 * u(rng);
    if (c < 3) w = Eigen::VectorXd::Unit(3, c);
    const Eigen::VectorXd mix = b * w;
    combos.push_back(Eigen::Map<const BrdfSamples>(mix.data(), mix.size() / 3, 3));
  }
  return combos;
}

// Combinations of a known 3-term basis with the size chosen from the data:
// sizes grow from 1 until one fits within 2%, each no worse than the last,
// and the choice is the true size. Then the range's edges: a range that
// ends below the truth never reaches 2% and says so, and one wider than the
// combinations is narrowed to them.
TEST(BasisFit, ChoosesTheSizeOfAKnownBasisFromTheData) {
  BasisFitOptions o;
  o.restarts = 1;
  o.grid = {6, 24};
  o.size_rule = BasisSizeRule{.min_terms = 1, .max_terms = 6};
  const std::vector<BrdfSamples> combos = known_three_term_combinations(o);
  const BasisFit fit = fit_brdf_basis(combos, o);
  for (const BasisSizePoint& p : fit.summary.size_curve)
    std::printf("N_m %d: mean %.3f%%, 95th %.3f%%, max %.3f%%, rms %.4f%%, %d rounds\n", p.terms, 100 * p.mean_error,
                100 * p.p95_error, 100 * p.max_error, 100 * p.rms_error, p.refine_rounds);
  std::printf("choice: %s\n", fit.summary.size_choice.c_str());
  ASSERT_EQ(fit.basis.size(), 3u);
  ASSERT_EQ(fit.summary.size_curve.size(), 3u);  // growth stops at the first size within 2%
  EXPECT_EQ(fit.weights.cols(), 3);
  EXPECT_LE(fit.summary.mean_error, 0.02);
  EXPECT_GT(fit.summary.size_curve[1].mean_error, 0.02);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(fit.summary.size_curve[k].terms, int(k) + 1);
  for (std::size_t k = 1; k < 3; ++k)  // each size starts from the last one's fit plus a term
    EXPECT_LE(fit.summary.size_curve[k].rms_error, fit.summary.size_curve[k - 1].rms_error * (1 + 1e-9));
  EXPECT_NE(fit.summary.size_choice.find("N_m = 3, the first size"), std::string::npos) << fit.summary.size_choice;

  o.size_rule = BasisSizeRule{.min_terms = 1, .max_terms = 2};
  const BasisFit below = fit_brdf_basis(combos, o);
  EXPECT_EQ(below.summary.size_curve.size(), 2u);
  EXPECT_EQ(below.basis.size(), 2u);  // the second term gains more than 0.5 points
  EXPECT_NE(below.summary.size_choice.find("no size up to 2 reached a mean error of 2.00%"), std::string::npos)
      << below.summary.size_choice;

  o.size_rule = BasisSizeRule{};  // 4 to 16 terms, for 3 combinations
  const BasisFit narrowed = fit_brdf_basis(std::vector<BrdfSamples>(combos.begin(), combos.begin() + 3), o);
  EXPECT_EQ(narrowed.basis.size(), 3u);
  EXPECT_EQ(narrowed.summary.size_choice.rfind("range narrowed to 3 to 3 terms (3 combinations); ", 0), 0u)
      << narrowed.summary.size_choice;
}

// Progress starts at zero before the first ACLS run, never goes back, and
// ends at its total; the random starts, run side by side, give the same fit
// on one thread as on all of them.
TEST(BasisFit, ProgressRunsFromZeroToTheEndAndTheFitIsTheSameOnAnyThreads) {
  BasisFitOptions o;
  o.restarts = 3;
  o.acls_iterations = 40;
  o.refine_rounds = 3;
  o.grid = {6, 24};
  o.terms = 3;
  const std::vector<BrdfSamples> combos = known_three_term_combinations(o);
  std::vector<std::size_t> done;
  std::size_t total = 0;
  o.progress = [&](std::size_t d, std::size_t t) {
    done.push_back(d);
    total = t;
  };
  const BasisFit all = fit_brdf_basis(combos, o);
  ASSERT_GE(done.size(), std::size_t(3 * o.acls_iterations));  // a step per ACLS iteration, at least
  EXPECT_EQ(done.front(), 0u);
  EXPECT_EQ(done.back(), total);
  for (std::size_t k = 1; k < done.size(); ++k) EXPECT_GE(done[k], done[k - 1]) << "step " << k;
  o.progress = nullptr;
  BasisFit one;
  {
    const tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    one = fit_brdf_basis(combos, o);
  }
  ASSERT_EQ(one.basis.size(), all.basis.size());
  for (std::size_t m = 0; m < all.basis.size(); ++m)
    EXPECT_EQ(tabulate_basis({one.basis[m]}, basis_fit_domain(o)), tabulate_basis({all.basis[m]}, basis_fit_domain(o)))
        << "term " << m;
  EXPECT_EQ(one.weights, all.weights);
  EXPECT_EQ(one.summary.acls_error, all.summary.acls_error);
}

// Every field out of range is refused, by name; no restarts (the
// deterministic start alone) is a valid fit that a gamut file records.
TEST(BasisFit, OptionsAreValidatedByField) {
  BasisFitOptions o;
  EXPECT_NO_THROW(o.validate());
  o.restarts = 0;
  EXPECT_NO_THROW(o.validate());
  const auto message = [](BasisFitOptions bad) {
    try {
      bad.validate();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  BasisFitOptions bad;
  bad.restarts = -1;
  EXPECT_EQ(message(bad), "basis fit options: restarts must be 0 to 1000, not -1");
  bad = {};
  bad.terms = 17;
  EXPECT_EQ(message(bad), "basis fit options: terms must be 1 to 16, not 17");
  bad = {};
  bad.refine_rounds = -3;
  EXPECT_EQ(message(bad), "basis fit options: refine_rounds must be 0 to 100000, not -3");
  bad = {};
  bad.size_rule = BasisSizeRule{.min_terms = 5, .max_terms = 4};
  EXPECT_EQ(message(bad), "basis fit options: size_rule.max_terms must be 5 to 16, not 4");
  bad.size_rule = BasisSizeRule{.enough = -0.1};
  EXPECT_EQ(message(bad), "basis fit options: size_rule.enough must be a relative error 0 to 1, not -0.100000");
  EXPECT_THROW(fit_brdf_basis({}, bad), Error);
}

}  // namespace
}  // namespace biscale::gamut
