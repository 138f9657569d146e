#include <gtest/gtest.h>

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
  EXPECT_THROW(fit_brdf_basis({}, bad), Error);
}

}  // namespace
}  // namespace biscale::gamut
