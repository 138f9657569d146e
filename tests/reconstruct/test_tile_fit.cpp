#include <gtest/gtest.h>

#include "../common/test_util.hpp"
#include "biscale/capture/virtual_lab.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/reconstruct/reconstruct.hpp"
#include "biscale/reconstruct/tile_fit.hpp"

namespace biscale::reconstruct {
namespace {

// Traces of known Cook-Torrance BRDFs, rendered with a finer quadrature than
// the fitter's and with 1% noise, must be fitted back: the recovered BRDF is
// compared with the truth by the core metric on the paper's domain.
TEST(TileFit, RecoversKnownCookTorranceBrdfsFromNoisyTraces) {
  const capture::Rig rig = capture::read_rig(test::samples_dir() / "rig" / "virtual_rig.json");
  const std::vector<Vec3> rays = capture::pixel_rays(rig.camera, rig.pose);
  const Vec3 centre = rig.pose.centre();
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.01);
  const CookTorrance truths[] = {{Rgb(0.05, 0.06, 0.04), Rgb(0.8, 0.7, 0.5), 0.2, 0.7},
                                 {Rgb(0.5, 0.2, 0.1), Rgb(0.3, 0.3, 0.3), 0.45, 0.8},
                                 {Rgb(0.02, 0.1, 0.3), Rgb(0.6, 0.6, 0.6), 0.12, 0.9}};
  const AngularDomain domain = AngularDomain::paper();
  FitOptions o;
  o.radiometric_scale = 1250.0;
  for (const CookTorrance& truth : truths) {
    TileTraces t;
    // A 3 x 3 block of pixels near the image centre, as a tile interior would give.
    for (int dy = 0; dy < 3; ++dy)
      for (int dx = 0; dx < 3; ++dx) {
        const int x = 500 + dx, y = 510 + dy;
        const Vec3 d = rays[std::size_t(y) * rig.camera.width + x];
        const Vec3 p = centre + (-centre.z() / d.z()) * d;
        PixelSample s{x, y, p.head<2>(), p, (centre - p).normalized(), 1.0};
        std::vector<Rgb> values;
        std::vector<bool> valid;
        for (const Vec3& light : rig.positions) {
          const Rgb l = capture::linear_light_radiance(truth, truth.alpha, p, s.view, rig.light, light, 24) * 1250.0;
          values.push_back(l * (1.0 + noise(rng)));
          valid.push_back(true);
        }
        t.pixels.push_back(s);
        t.values.push_back(values);
        t.valid.push_back(valid);
      }
    // Free f0: the traces are fitted to the noise, but the Fresnel shape is
    // not identifiable from one view (see FitOptions::fixed_f0).
    const TileFit free = fit_tile(rig, t, o);
    EXPECT_LT(free.rms_residual, 0.02);
    std::printf("  with free f0: error %.2f%% (f0 %.3f for %.3f)\n",
                100 * relative_brdf_error(Brdf(truth), Brdf(free.brdf), domain), free.brdf.f0, truth.f0);
    o.fixed_f0 = truth.f0;
    const TileFit fit = fit_tile(rig, t, o);
    o.fixed_f0.reset();
    const double e = relative_brdf_error(Brdf(truth), Brdf(fit.brdf), domain);
    std::printf(
        "fit of a known Cook-Torrance (alpha %.2f): error %.2f%%, residual %.2f%%, alpha %.3f, kd %.3f %.3f %.3f\n",
        truth.alpha, 100 * e, 100 * fit.rms_residual, fit.brdf.alpha, fit.brdf.kd[0], fit.brdf.kd[1], fit.brdf.kd[2]);
    EXPECT_TRUE(fit.converged);
    EXPECT_LT(e, 0.02);
    EXPECT_LT(fit.rms_residual, 0.02);
    EXPECT_TRUE(fit.flags.empty());
  }
}

// Tiles of one f0 and different kd, ks and roughness, rendered with the
// fitter's own forward model and no noise: the profile of the summed costs
// has its minimum (zero) at their f0, and the search lands there.
TEST(TileFit, FindsTheF0TilesShare) {
  const capture::Rig rig = capture::read_rig(test::samples_dir() / "rig" / "virtual_rig.json");
  const std::vector<Vec3> rays = capture::pixel_rays(rig.camera, rig.pose);
  const Vec3 centre = rig.pose.centre();
  FitOptions o;
  o.radiometric_scale = 1250.0;
  const CookTorrance looks[] = {{Rgb(0.05, 0.06, 0.04), Rgb(0.8, 0.7, 0.5), 0.2, 0.55},
                                {Rgb(0.5, 0.2, 0.1), Rgb(0.3, 0.3, 0.3), 0.35, 0.55},
                                {Rgb(0.02, 0.1, 0.3), Rgb(0.6, 0.6, 0.6), 0.12, 0.55},
                                {Rgb(0.3, 0.3, 0.3), Rgb(0.9, 0.9, 0.9), 0.25, 0.55}};
  std::vector<TileTraces> tiles;
  int row = 300;
  for (const CookTorrance& truth : looks) {
    TileTraces t;
    for (int dx = 0; dx < 4; ++dx) {
      const int x = 200 + 150 * dx, y = row;
      const Vec3 d = rays[std::size_t(y) * rig.camera.width + x];
      const Vec3 p = centre + (-centre.z() / d.z()) * d;
      PixelSample s{x, y, p.head<2>(), p, (centre - p).normalized(), 1.0};
      std::vector<Rgb> values;
      for (const Vec3& light : rig.positions)
        values.push_back(
            capture::linear_light_radiance(truth, truth.alpha, p, s.view, rig.light, light, o.nodes_per_side) *
            o.radiometric_scale);
      t.pixels.push_back(s);
      t.values.push_back(values);
      t.valid.push_back(std::vector<bool>(values.size(), true));
    }
    tiles.push_back(std::move(t));
    row += 150;
  }
  std::size_t reported = 0;
  const SharedF0 f = fit_shared_f0(rig, tiles, o, [&](std::size_t done, std::size_t total) {
    EXPECT_EQ(total, std::size_t(shared_f0_evaluations()));
    EXPECT_GE(done, reported);
    reported = done;
  });
  std::printf("shared f0 of 4 exact tiles: %.4f (truth 0.55), %zu evaluations:", f.f0, f.profile.size());
  for (const auto& [f0, cost] : f.profile) std::printf(" %.3f:%.3g", f0, cost);
  std::printf("\n");
  EXPECT_EQ(f.tiles, 4);
  EXPECT_NEAR(f.f0, 0.55, 0.005);
  // Exact traces determine it sharply: only f0 near the truth fit within 1%.
  EXPECT_NEAR(f.low, 0.55, 0.005);
  EXPECT_NEAR(f.high, 0.55, 0.005);
  EXPECT_LE(f.profile.size(), std::size_t(shared_f0_evaluations()));
  EXPECT_EQ(reported, f.profile.size());
  EXPECT_TRUE(std::is_sorted(f.profile.begin(), f.profile.end()));
  for (const auto& [f0, cost] : f.profile) EXPECT_GE(cost, f.cost);
}

TEST(TileFit, FlagsTilesWithoutUsableData) {
  const capture::Rig rig = capture::read_rig(test::samples_dir() / "rig" / "virtual_rig.json");
  TileTraces t;
  const TileFit none = fit_tile(rig, t, {});
  EXPECT_EQ(none.pixels_used, 0);
  EXPECT_NE(std::find(none.flags.begin(), none.flags.end(), "few-pixels"), none.flags.end());
  PixelSample s{0, 0, {50, 50}, {50, 50, 0}, Vec3(0, -0.5, 1).normalized(), 1.0};
  t.pixels = {s, s};
  t.values.assign(2, std::vector<Rgb>(rig.positions.size(), Rgb::Constant(5000.0)));
  t.valid.assign(2, std::vector<bool>(rig.positions.size(), false));  // all saturated
  const TileFit saturated = fit_tile(rig, t, {});
  EXPECT_NE(std::find(saturated.flags.begin(), saturated.flags.end(), "saturated"), saturated.flags.end());
  EXPECT_NE(std::find(saturated.flags.begin(), saturated.flags.end(), "low-signal"), saturated.flags.end());
}

TEST(TileFit, OptionsAreValidatedByField) {
  EXPECT_NO_THROW(FitOptions{}.validate());
  FitOptions o;
  o.noise = 0.0;
  EXPECT_EQ(test::error_of([&] { o.validate(); }), "tile fit options: noise must be in (0, 1), not 0.000000");
  o = {};
  o.fixed_f0 = 2.0;
  EXPECT_NE(test::error_of([&] { o.validate(); }).find("fixed_f0 must be in [0, 1]"), std::string::npos);
  o = {};
  o.max_pixels = 0;
  ReconstructOptions r;
  r.fit = o;
  EXPECT_NE(test::error_of([&] { r.validate(); }).find("max_pixels"), std::string::npos);
}

}  // namespace
}  // namespace biscale::reconstruct
