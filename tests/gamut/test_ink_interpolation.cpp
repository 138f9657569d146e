#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <numeric>
#include <random>

#include "../common/test_util.hpp"
#include "biscale/gamut/ink_interpolation.hpp"

namespace biscale::gamut {
namespace {

// Combinations on a 3-level grid of 4 channels (81, as a small chart).
Eigen::MatrixXd grid_inks() {
  Eigen::MatrixXd inks(81, 4);
  for (int k = 0; k < 81; ++k)
    for (int c = 0, rest = k; c < 4; ++c, rest /= 3) inks(k, c) = 0.5 * (rest % 3);
  return inks;
}

// Basis weights affine in the ink values, all valid (w >= 0, sum <= 1).
struct AffineResponse {
  Eigen::MatrixXd a = Eigen::MatrixXd(3, 4);
  Eigen::VectorXd b = Eigen::VectorXd::Constant(3, 0.05);
  AffineResponse() {
    a << 0.05, 0.01, 0.02, 0.00,  //
        0.00, 0.04, 0.01, 0.03,   //
        0.02, 0.00, 0.05, 0.01;
  }
  Eigen::VectorXd at(const Eigen::VectorXd& ink) const { return a * ink + b; }
  Eigen::MatrixXd table(const Eigen::MatrixXd& inks) const { return (inks * a.transpose()).rowwise() + b.transpose(); }
};

TEST(InkInterpolation, ReproducesAnAffineResponseBetweenTheMeasuredCombinations) {
  // Locally linear weights sum to one, so a response affine in the ink is
  // reproduced at the ink they reconstruct; where the K nearest span ink
  // space (near a grid point: it and its neighbour towards the request in
  // every channel), that ink is the request and the response is exact.
  const Eigen::MatrixXd inks = grid_inks();
  const AffineResponse response;
  InterpolationOptions options;
  options.regularization = 1e-12;
  const InkInterpolation interpolation(inks, response.table(inks), Eigen::MatrixXd::Identity(3, 3), options);
  EXPECT_EQ(interpolation.channels(), 4);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0), offset(0.02, 0.1);
  for (int q = 0; q < 50; ++q) {
    Eigen::VectorXd ink(4), near_centre(4);
    for (Eigen::Index c = 0; c < 4; ++c) {
      ink[c] = u(rng);
      near_centre[c] = 0.5 + (u(rng) < 0.5 ? -1 : 1) * offset(rng);
    }
    const InterpolatedWeights r = interpolation.interpolate(ink);
    ASSERT_EQ(r.neighbours.size(), 5u);
    EXPECT_NEAR(std::accumulate(r.coefficients.begin(), r.coefficients.end(), 0.0), 1.0, 1e-12);
    Eigen::VectorXd reconstructed = Eigen::VectorXd::Zero(4);
    for (std::size_t k = 0; k < 5; ++k) reconstructed += r.coefficients[k] * inks.row(r.neighbours[k]).transpose();
    EXPECT_LT((r.weights - response.at(reconstructed)).cwiseAbs().maxCoeff(), 1e-9) << "request " << q;
    // No worse than the nearest measured combination alone.
    EXPECT_LE((reconstructed - ink).norm(), (inks.row(r.neighbours[0]).transpose() - ink).norm() + 1e-9);
    // The neighbours are the K nearest combinations in ink space.
    double farthest = 0.0;
    for (int n : r.neighbours) farthest = std::max(farthest, (inks.row(n).transpose() - ink).norm());
    int nearer = 0;
    for (Eigen::Index k = 0; k < inks.rows(); ++k) nearer += (inks.row(k).transpose() - ink).norm() < farthest - 1e-12;
    EXPECT_LE(nearer, 4);
    EXPECT_LT((interpolation.interpolate(near_centre).weights - response.at(near_centre)).cwiseAbs().maxCoeff(), 1e-9)
        << "request " << q << " near the centre";
  }
}

// Combinations on an n-level grid of 4 channels.
Eigen::MatrixXd level_grid(int n) {
  const int count = n * n * n * n;
  Eigen::MatrixXd inks(count, 4);
  for (int k = 0; k < count; ++k)
    for (int c = 0, rest = k; c < 4; ++c, rest /= n) inks(k, c) = double(rest % n) / (n - 1);
  return inks;
}

// A response affine in a bent coordinate of every channel, g(c) = 1 - (1 - c)^2
// (as dot gain bends a printer's).
double bent(double c) { return 1.0 - (1.0 - c) * (1.0 - c); }

TEST(InkInterpolation, ToneCurvesStraightenAResponseBentPerChannel) {
  const Eigen::MatrixXd inks = level_grid(5);
  const AffineResponse response;
  const auto bend = [](const Eigen::VectorXd& ink) { return ink.unaryExpr([](double c) { return bent(c); }).eval(); };
  Eigen::MatrixXd table(inks.rows(), 3);
  for (Eigen::Index k = 0; k < inks.rows(); ++k) table.row(k) = response.at(bend(inks.row(k).transpose())).transpose();
  const Eigen::Matrix3d gram = Eigen::Vector3d(1.0, 2.0, 0.5).asDiagonal();
  // Every step of a channel moves the weights by A_c (g(b) - g(a)), whatever
  // the other channels: the curve is g at the levels (g(0) = 0, g(1) = 1),
  // and its monotone cubic follows g between them.
  const std::vector<ToneCurve> curves = estimate_tone_curves(inks, table, gram);
  ASSERT_EQ(curves.size(), 4u);
  for (const ToneCurve& t : curves) {
    ASSERT_EQ(t.coverage().size(), 5u);
    for (std::size_t k = 0; k < 5; ++k) {
      EXPECT_DOUBLE_EQ(t.coverage()[k], 0.25 * double(k));
      EXPECT_NEAR(t.linearised()[k], bent(t.coverage()[k]), 1e-12);
      EXPECT_NEAR(t(t.coverage()[k]), t.linearised()[k], 1e-15);
    }
    for (double c = 0.0; c <= 1.0; c += 1.0 / 64) {
      EXPECT_NEAR(t(c), bent(c), 0.01) << c;
      EXPECT_LE(t(c), t(c + 1.0 / 64));
    }
  }
  // In tone space the locally linear weights reproduce the response at the
  // tone coordinates they reconstruct, and so follow the bend inside a
  // level step, where coverage space takes its chord.
  InterpolationOptions tone, coverage;
  tone.regularization = coverage.regularization = 1e-12;
  coverage.space = InkSpace::coverage;
  const InkInterpolation by_tone(inks, table, gram, tone), by_coverage(inks, table, gram, coverage);
  EXPECT_EQ(by_tone.tone_curves()[2].linearised(), curves[2].linearised());
  EXPECT_EQ(by_coverage.tone_curves()[2].linearised(), (std::vector<double>{0.0, 1.0}));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> offset(0.005, 0.02);
  double tone_error = 0.0, coverage_error = 0.0;
  for (int q = 0; q < 40; ++q) {
    // Just above a grid point in every channel: in both spaces the 5 nearest
    // are that point and its next level in each channel, which span.
    Eigen::VectorXd ink(4), t(4);
    for (Eigen::Index c = 0; c < 4; ++c) {
      ink[c] = 0.5 + offset(rng);
      t[c] = curves[std::size_t(c)](ink[c]);
    }
    const Eigen::VectorXd by_t = by_tone.interpolate(ink).weights;
    EXPECT_LT((by_t - response.at(t)).cwiseAbs().maxCoeff(), 1e-9) << "request " << q;
    tone_error += (by_t - response.at(bend(ink))).norm();
    coverage_error += (by_coverage.interpolate(ink).weights - response.at(bend(ink))).norm();
  }
  std::printf("bent response: mean error %.2e in tone space, %.2e in coverage space\n", tone_error / 40,
              coverage_error / 40);
  EXPECT_LT(tone_error, 0.5 * coverage_error);
}

TEST(InkInterpolation, ToneCurvesOfSparseChartsFallBackInsteadOfFailing) {
  // Channel 0: levels 0, 0.5, 1 but no pair across 0.5..1 (that interval
  // takes the mean slope); channel 1: one level (identity); channel 2: no
  // effect at all (identity); channel 3: one interval without effect (its
  // slope is the floor, so the curve still increases).
  Eigen::MatrixXd inks(6, 4), table(6, 2);  // rows: combinations
  inks << 0.0, 0.2, 0.0, 0.0,               //
      0.5, 0.2, 0.0, 0.0,                   //
      1.0, 0.2, 1.0, 0.5,                   //
      0.0, 0.2, 1.0, 0.0,                   //
      0.0, 0.2, 1.0, 0.5,                   //
      0.0, 0.2, 1.0, 1.0;
  table << 0.0, 0.0,  //
      0.2, 0.0,       //
      0.1, 0.1,       //
      0.0, 0.0,       //
      0.0, 0.0,       //
      0.3, 0.0;
  const std::vector<ToneCurve> curves = estimate_tone_curves(inks, table, Eigen::Matrix2d::Identity());
  EXPECT_EQ(curves[0].coverage(), (std::vector<double>{0.0, 0.5, 1.0}));
  EXPECT_NEAR(curves[0].linearised()[1], 0.5, 1e-12);  // the measured slope, continued
  EXPECT_EQ(curves[1].linearised(), (std::vector<double>{0.0, 1.0}));
  EXPECT_EQ(curves[2].linearised(), (std::vector<double>{0.0, 1.0}));
  ASSERT_EQ(curves[3].coverage(), (std::vector<double>{0.0, 0.5, 1.0}));
  // Slopes 0 -> floor (1e-3 of the mean 0.3 per unit) and 0.6 per unit.
  EXPECT_NEAR(curves[3].linearised()[1], 1.5e-4 / (1.5e-4 + 0.3), 1e-12);
  for (const ToneCurve& t : curves)
    for (std::size_t k = 1; k < t.linearised().size(); ++k) EXPECT_GT(t.linearised()[k], t.linearised()[k - 1]);
}

TEST(InkInterpolation, AMeasuredCombinationIsItselfUnlessLeftOut) {
  const Eigen::MatrixXd inks = grid_inks();
  const AffineResponse response;
  Eigen::MatrixXd table = response.table(inks);
  table.row(40) += Eigen::VectorXd::Constant(3, 0.1).transpose();  // off the affine response
  const InkInterpolation interpolation(inks, table, Eigen::MatrixXd::Identity(3, 3), {});
  const InterpolatedWeights self = interpolation.interpolate(inks.row(40).transpose());
  EXPECT_EQ(self.neighbours, std::vector<int>{40});
  EXPECT_EQ(self.coefficients, std::vector<double>{1.0});
  EXPECT_EQ(self.weights, table.row(40).transpose());
  const InterpolatedWeights out = interpolation.interpolate(inks.row(40).transpose(), 40);
  EXPECT_EQ(out.neighbours.size(), 5u);
  EXPECT_EQ(std::count(out.neighbours.begin(), out.neighbours.end(), 40), 0);
  EXPECT_LT((out.weights - response.at(inks.row(40).transpose())).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(InkInterpolation, ProjectsOntoTheValidWeightsInTheBrdfMetric) {
  // Every neighbour's weights (0.9, 0.9, 0) sum past 1; the nearest valid
  // weights under the identity metric are (0.5, 0.5, 0), and under a metric
  // that makes the second term costly to change, the first term gives way.
  const Eigen::MatrixXd inks = grid_inks();
  Eigen::MatrixXd table(81, 3);
  table.rowwise() = Eigen::RowVector3d(0.9, 0.9, 0.0);
  const Eigen::VectorXd ink = Eigen::VectorXd::Constant(4, 0.3);
  const InkInterpolation plain(inks, table, Eigen::MatrixXd::Identity(3, 3), {});
  EXPECT_LT((plain.interpolate(ink).weights - Eigen::Vector3d(0.5, 0.5, 0.0)).cwiseAbs().maxCoeff(), 1e-9);
  const Eigen::Matrix3d weighted = Eigen::Vector3d(1.0, 9.0, 1.0).asDiagonal();
  const InkInterpolation skewed(inks, table, weighted, {});
  // min (v1 - 0.9)^2 + 9 (v2 - 0.9)^2 with v1 + v2 = 1: v1 = 0.18, v2 = 0.82.
  EXPECT_LT((skewed.interpolate(ink).weights - Eigen::Vector3d(0.18, 0.82, 0.0)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(InkInterpolation, OptionsAndTablesAreChecked) {
  EXPECT_NO_THROW(InterpolationOptions{}.validate());
  InterpolationOptions options;
  options.neighbours = 0;
  EXPECT_EQ(test::error_of([&] { options.validate(); }),
            "ink interpolation options: neighbours must be 1 to 64, not 0");
  options = {};
  options.regularization = std::nan("");
  EXPECT_NE(test::error_of([&] { options.validate(); }).find("regularization must be positive and finite"),
            std::string::npos);
  const Eigen::MatrixXd inks = grid_inks();
  options = {};
  EXPECT_EQ(test::error_of([&] {
              InkInterpolation(inks * 2.0, Eigen::MatrixXd::Zero(81, 3), Eigen::MatrixXd::Identity(3, 3), options);
            }),
            "ink interpolation: ink values must lie in [0, 1]");
  EXPECT_EQ(to_string(ink_space_from_string("coverage", "x")), "coverage");
  EXPECT_EQ(test::error_of([] { ink_space_from_string("ink", "--ink-space"); }),
            "--ink-space: ink space must be \"tone\" or \"coverage\", not \"ink\"");
  options.neighbours = 64;
  EXPECT_NE(test::error_of([&] {
              InkInterpolation(inks.topRows(10), Eigen::MatrixXd::Zero(10, 3), Eigen::MatrixXd::Identity(3, 3),
                               options);
            }).find("64 neighbours from 10 measured combinations"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] {
              InkInterpolation(inks, Eigen::MatrixXd::Zero(80, 3), Eigen::MatrixXd::Identity(3, 3), {});
            }).find("81 combinations with 80 weight vectors"),
            std::string::npos);
}

}  // namespace
}  // namespace biscale::gamut
