#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/tabulated_brdf.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "biscale/mapping/render.hpp"

namespace biscale::mapping {
namespace {

using namespace test;

// A width x height surface that tiles one periodic patch, every patch's
// facet f carrying ink inks[f].
Surface uniform_surface(const HeightField& patch, const std::vector<gamut::InkValues>& inks, int width, int height) {
  Surface s;
  s.width = width;
  s.height = height;
  s.geometry = patch.geometry();
  const int n = patch.n();
  for (int j = 0; j < s.rows(); ++j)
    for (int i = 0; i < s.columns(); ++i) s.heights.push_back(patch.height(i % n, j % n));
  for (int j = 0; j + 1 < s.rows(); ++j)
    for (int i = 0; i + 1 < s.columns(); ++i) s.diagonals.push_back(patch.diagonal(i % n, j % n));
  s.terms = int(basis().size());
  s.channels = int(sample_gamut().data().channels.size());
  s.weights.assign(std::size_t(width * height * patch.facet_count() * s.terms), 0.0);
  for (int p = 0; p < width * height; ++p)
    for (const auto& ink : inks) s.inks.insert(s.inks.end(), ink.begin(), ink.end());
  return s;
}

// Facet f's ink: entry (7 f + 3) of the gamut's lookup table, so that facets differ.
std::vector<gamut::InkValues> varied_inks(int facets) {
  const auto& entries = sample_gamut().lookup_inks();
  std::vector<gamut::InkValues> inks;
  for (int f = 0; f < facets; ++f) inks.push_back(entries[std::size_t(7 * f + 3) % entries.size()]);
  return inks;
}

Eigen::MatrixXd ink_weights(const std::vector<gamut::InkValues>& inks) {
  Eigen::MatrixXd w(Eigen::Index(inks.size()), Eigen::Index(basis().size()));
  for (std::size_t f = 0; f < inks.size(); ++f)
    w.row(Eigen::Index(f)) = sample_gamut().weights_of(inks[f]).weights.transpose();
  return w;
}

Svbrdf palette_svbrdf(const Brdf& brdf, int width, int height) {
  Svbrdf s;
  s.width = width;
  s.height = height;
  s.reflectance =
      SvbrdfPalette{{brdf}, {nlohmann::json::object()}, std::vector<std::uint32_t>(std::size_t(width * height), 0)};
  s.normals.assign(std::size_t(width * height), Eigen::Vector3f::UnitZ());
  s.tangents.assign(std::size_t(width * height), Eigen::Vector3f::UnitX());
  return s;
}

// A latitude-longitude map of random radiance.
ImageF random_environment(int width, int height, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  ImageF map(width, height, 3);
  for (float& v : map.data) v = u(rng);
  return map;
}

TEST(Render, AFlatSurfaceWithOneInkRendersAsThatInksBrdf) {
  const HeightField flat = HeightField::flat({});
  const gamut::InkValues ink = sample_gamut().lookup_inks()[11];
  const Surface s = uniform_surface(flat, std::vector<gamut::InkValues>(std::size_t(flat.facet_count()), ink), 3, 2);
  const Eigen::VectorXd w = sample_gamut().weights_of(ink).weights;
  RenderOptions o;
  o.view = from_spherical(0.4, 2.0);
  for (const Lighting& light : {Lighting::point(from_spherical(0.9, 0.3), Rgb(1.0, 0.5, 2.0)),
                                Lighting::environment(random_environment(64, 32, 5), {6, 24})}) {
    Rgb want = Rgb::Zero();  // the ink's BRDF times the cosine, summed over the lights
    for (std::size_t k = 0; k < light.directions.size(); ++k)
      for (std::size_t m = 0; m < basis().size(); ++m)
        want += w[Eigen::Index(m)] * basis()[m].eval(light.directions[k], o.view) * light.directions[k].z() *
                light.irradiance[k];
    const ImageF image = render_surface(s, sample_gamut(), light, o);
    ASSERT_EQ(image.width, 3);
    ASSERT_EQ(image.height, 2);
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 3; ++x)
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(image.at(x, y, c), want[c], 1e-6 * want[c]) << x << ", " << y;
  }
}

TEST(Render, AKnownBiscaleSurfaceRendersAsItsInput) {
  // The input is the print itself: every pixel's BRDF the effective BRDF of
  // the surface's one periodic patch (with its inks), tabulated on a grid.
  // Where a pixel's real neighbours are its periodic tiling (away from the
  // print's edge), predicted and input agree, under any light of the grid.
  const BiscalePatch material = random_material(3);
  const std::vector<gamut::InkValues> inks = varied_inks(material.field.facet_count());
  const ThetaPhiGrid grid{8, 16};
  const AngularDomain domain = AngularDomain::from_grid(grid);
  RenderOptions o;
  o.neighbours = 2;
  o.subdivisions = 8;
  const FacetVisibility visibility(material.field, domain, {o.subdivisions});
  const BrdfSamples f = effective_brdf(material.field, visibility, domain, basis(), ink_weights(inks));
  std::vector<Eigen::Array3f> rho;
  for (std::size_t p = 0; p < domain.pair_count(); ++p)
    rho.push_back((f.row(Eigen::Index(p)).transpose() / domain.incident.directions[p % grid.size()].z()).cast<float>());
  const Svbrdf input = palette_svbrdf(TabulatedBrdf(grid, grid, rho), 5, 5);
  const Surface s = uniform_surface(material.field, inks, 5, 5);
  for (const auto& [light, view] :
       {std::pair{grid.index(7, 9), grid.index(0, 0)}, {grid.index(3, 3), grid.index(2, 1)}}) {
    o.view = grid.direction(view);
    const Lighting lighting = Lighting::point(grid.direction(light));
    const ImageF predicted = render_surface(s, sample_gamut(), lighting, o);
    const ImageF want = render_svbrdf(input, lighting, o);
    double corner = 0.0;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(predicted.at(2, 2, c), want.at(2, 2, c), 1e-5 * want.at(2, 2, c)) << "light " << light;
      corner += std::abs(predicted.at(0, 0, c) - want.at(0, 0, c)) / want.at(0, 0, c);
    }
    std::printf("light %d, view %d: centre pixel predicted %.6f, input %.6f (green); corner pixel off by %.3f%%\n",
                light, view, predicted.at(2, 2, 1), want.at(2, 2, 1), 100 * corner / 3);
    // The corner pixel has nothing beyond the print's edge to shadow it from
    // a low light behind it (towards -x, -y).
    if (light == grid.index(7, 9)) {
      EXPECT_GT(corner, 1e-4);
    }
  }
}

TEST(Render, EnvironmentMapsAreIntegratedOverTheGridsCells) {
  const ThetaPhiGrid grid{8, 32};
  // A constant map brings its radiance times each cell's solid angle.
  ImageF constant(64, 32, 3, 0.7f);
  const Lighting uniform = Lighting::environment(constant, grid);
  ASSERT_EQ(uniform.directions.size(), std::size_t(grid.size()));
  double total = 0.0;
  for (int k = 0; k < grid.size(); ++k) {
    EXPECT_NEAR(uniform.irradiance[std::size_t(k)][1], 0.7f * grid.solid_angle(k / grid.n_phi), 1e-12);
    EXPECT_NEAR((uniform.directions[std::size_t(k)] - grid.direction(k)).norm(), 0.0, 1e-15);
    total += uniform.irradiance[std::size_t(k)][0] / 0.7f;
  }
  EXPECT_NEAR(total, 2.0 * kPi, 1e-12);
  // So does a map coarser than the grid (cells without a pixel centre).
  const Lighting coarse = Lighting::environment(ImageF(4, 2, 3, 0.7f), grid);
  for (int k = 0; k < grid.size(); ++k)
    EXPECT_NEAR(coarse.irradiance[std::size_t(k)][2], uniform.irradiance[std::size_t(k)][2], 1e-12);
  // One bright pixel lights the cell of its direction (theta from the top
  // row, phi from +X at the left edge) with its radiance times its solid angle.
  ImageF dark(64, 32, 3, 0.0f);
  const int u = 21, v = 5;
  dark.at(u, v, 0) = 3.0f;
  const Lighting spot = Lighting::environment(dark, grid);
  const double theta = kPi * (v + 0.5) / 32, phi = 2 * kPi * (u + 0.5) / 64;
  const double pixel_solid_angle = 2 * kPi / 64 * (std::cos(kPi * v / 32) - std::cos(kPi * (v + 1) / 32));
  const int lit = grid.index(int(theta / grid.theta_step()), int(phi / grid.phi_step()));
  for (int k = 0; k < grid.size(); ++k) {
    EXPECT_NEAR(spot.irradiance[std::size_t(k)][0], k == lit ? 3.0 * pixel_solid_angle : 0.0, 1e-12) << k;
    EXPECT_EQ(spot.irradiance[std::size_t(k)][1], 0.0);
  }
  EXPECT_GT(spot.directions[std::size_t(lit)].dot(from_spherical(theta, phi)), std::cos(grid.theta_step()));
  // The lower half (below the print's horizon) brings nothing.
  ImageF ground(64, 32, 3, 0.0f);
  for (int y = 16; y < 32; ++y)
    for (int x = 0; x < 64; ++x) ground.at(x, y, 1) = 5.0f;
  for (const Rgb& e : Lighting::environment(ground, grid).irradiance) EXPECT_EQ(e.sum(), 0.0);
  // Not RGB, or not finite: refused.
  EXPECT_THROW(Lighting::environment(ImageF(64, 32, 1, 1.0f), grid), Error);
  constant.at(3, 4, 1) = std::nanf("");
  EXPECT_THROW(Lighting::environment(constant, grid), Error);
}

TEST(Render, TheSameOnAnyThreadsAndBadOptionsAreRefused) {
  const BiscalePatch material = random_material(5);
  const Surface s = uniform_surface(material.field, varied_inks(material.field.facet_count()), 3, 3);
  const Lighting env = Lighting::environment(random_environment(32, 16, 9), {4, 16});
  const auto run = [&](int threads) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    return render_surface(s, sample_gamut(), env, RenderOptions{});
  };
  EXPECT_TRUE(run(2) == run(1));
  RenderOptions o;
  o.view = Vec3(1.0, 0.0, 0.0);
  EXPECT_THROW(render_surface(s, sample_gamut(), env, o), Error);
  o = {};
  o.neighbours = 9;
  EXPECT_THROW(render_svbrdf(palette_svbrdf(Lambertian{}, 2, 2), env, o), Error);
  Lighting unequal = env;
  unequal.irradiance.pop_back();
  EXPECT_THROW(render_svbrdf(palette_svbrdf(Lambertian{}, 2, 2), unequal, {}), Error);
  EXPECT_THROW(Lighting::point(Vec3(0.0, 1.0, -0.1).normalized()), Error);
  Surface other = s;
  other.channels = 3;
  EXPECT_THROW(render_surface(other, sample_gamut(), env, {}), Error);
}

}  // namespace
}  // namespace biscale::mapping
