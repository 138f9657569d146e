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
