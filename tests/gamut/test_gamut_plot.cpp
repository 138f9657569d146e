#include <gtest/gtest.h>

#include <functional>

#include "biscale/core/error.hpp"
#include "biscale/gamut/gamut_plot.hpp"

namespace biscale::gamut {
namespace {

// Two inks: channel R moves the mixture from a smooth lobe on a green ground
// to a rough one on a red ground, at the same specular albedo; W does nothing.
Gamut two_lobe_gamut() {
  GamutData d;
  d.channels = {"R", "W"};
  d.options.lut_levels = 3;
  d.basis = {CookTorrance{Rgb(0, 0.3, 0), Rgb(1, 1, 1), 0.1, 0.5},
             CookTorrance{Rgb(0.3, 0, 0), Rgb(1, 1, 1), 0.4, 0.5}};
  d.fit.mean_error = 0.01;
  std::vector<Eigen::RowVector2d> weights;
  for (int r = 0; r < 3; ++r)
    for (int w = 0; w < 3; ++w) {
      d.measured_inks.push_back({std::uint8_t(r * 255 / 2), std::uint8_t(w * 255 / 2)});
      weights.emplace_back(0.5 * (1.0 - r / 2.0), 0.5 * r / 2.0);
    }
  d.measured_weights.resize(Eigen::Index(weights.size()), 2);
  for (std::size_t k = 0; k < weights.size(); ++k) d.measured_weights.row(Eigen::Index(k)) = weights[k];
  d.measured_errors.assign(weights.size(), 0.01);
  d.measured_brdfs.resize(weights.size());
  return Gamut(d);
}

// The centroid of the pixels that `pick` selects.
Eigen::Vector2d centroid(const ImageF& img, const std::function<bool(float, float, float)>& pick) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int count = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (pick(img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2))) {
        sum += Eigen::Vector2d(x, y);
        ++count;
      }
  EXPECT_GT(count, 0);
  return sum / std::max(count, 1);
}

TEST(GamutPlot, PlacesCombinationsByRoughnessAndAlbedoColouredByTheirDiffuse) {
  const Gamut g = two_lobe_gamut();
  const ImageF plot = plot_isotropic_gamut(g);
  EXPECT_EQ(plot.width, 900);
  EXPECT_EQ(plot.height, 640);
  // Pure smooth lobe (green ground), pure rough lobe (red), and their even
  // mixture (yellow), whose albedo-weighted roughness is halfway between.
  const Eigen::Vector2d green =
      centroid(plot, [](float r, float g, float b) { return g > 0.8f && r < 0.1f && b < 0.1f; });
  const Eigen::Vector2d red =
      centroid(plot, [](float r, float g, float b) { return r > 0.8f && g < 0.1f && b < 0.1f; });
  const Eigen::Vector2d yellow =
      centroid(plot, [](float r, float g, float b) { return r > 0.8f && g > 0.8f && b < 0.1f; });
  EXPECT_LT(green.x() + 100, red.x());  // rougher to the right
  EXPECT_NEAR((yellow.x() - green.x()) / (red.x() - green.x()), 0.5, 0.02);
  EXPECT_NEAR(green.y(), red.y(), 1.0);  // the same specular albedo
  EXPECT_NEAR(green.y(), yellow.y(), 1.0);
}

TEST(GamutPlot, DrawsEachBasisTermInItsOwnCell) {
  const Gamut g = two_lobe_gamut();
  const ImageF basis = plot_basis(g, 100);
  EXPECT_EQ(basis.width, 200);
  EXPECT_EQ(basis.height, 124);
  // Each cell shows its own term's diffuse colour beside the white highlight.
  Eigen::Vector3d cell[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  for (int y = 24; y < basis.height; ++y)
    for (int x = 0; x < basis.width; ++x)
      for (int c = 0; c < 3; ++c) cell[x / 100][c] += basis.at(x, y, c);
  EXPECT_GT(cell[0][1], 1.2 * cell[0][0]);
  EXPECT_GT(cell[1][0], 1.2 * cell[1][1]);
}

// The basis-size curve: the mean (blue) falls from left to right, the chosen
// size is marked, and a gamut of a fixed N_m has no curve to draw.
TEST(GamutPlot, DrawsTheBasisSizeCurve) {
  EXPECT_THROW(plot_basis_sizes(two_lobe_gamut()), Error);
  GamutData d = two_lobe_gamut().data();
  d.options.basis.size_rule = BasisSizeRule{.min_terms = 1, .max_terms = 4};
  d.fit.size_curve = {{1, 0.08, 0.15, 0.30, 0.10, 3}, {2, 0.015, 0.03, 0.05, 0.02, 5}};
  const ImageF plot = plot_basis_sizes(Gamut(d), 640, 420);
  EXPECT_EQ(plot.width, 640);
  EXPECT_EQ(plot.height, 420);
  const Eigen::Vector2d mean_points =
      centroid(plot, [](float r, float g, float b) { return b > 0.2f && r < 0.15f && g < 0.2f && b > 2 * g; });
  // The mean's line runs from high on the left to low on the right: its
  // pixels' centroid lies between, below the plot's middle height.
  EXPECT_GT(mean_points.x(), 150);
  EXPECT_LT(mean_points.x(), 500);
  EXPECT_GT(mean_points.y(), 420 / 2);
}

}  // namespace
}  // namespace biscale::gamut
