#include <gtest/gtest.h>

#include <random>

#include "../common/test_util.hpp"
#include "biscale/capture/virtual_inks.hpp"

namespace biscale::capture {
namespace {

class VirtualInks : public ::testing::Test {
 protected:
  VirtualInkSet inks = VirtualInkSet::read(test::samples_dir() / "inks" / "virtual_inks.json");
};

TEST_F(VirtualInks, AreReciprocalAndConserveEnergy) {
  std::mt19937 rng(1);
  double max_albedo = 0.0;
  for (int combo = 0; combo < 16; ++combo) {
    std::vector<std::uint8_t> c(4);
    for (int k = 0; k < 4; ++k) c[k] = (combo >> k) & 1 ? 255 : 0;
    const VirtualInkBrdf b = inks.brdf(c);
    for (int k = 0; k < 300; ++k) {
      const Vec3 wi = test::random_upper(rng), wo = test::random_upper(rng);
      EXPECT_LT(test::rel_diff(b.eval(wi, wo), b.eval(wo, wi)), 1e-12);
    }
    for (double t : {0.0, 0.7, 1.3}) {
      const Rgb a = test::directional_albedo(b, from_spherical(t, 0.2), 300, 600);
      max_albedo = std::max(max_albedo, a.maxCoeff());
      EXPECT_LE(a.maxCoeff(), 1.0) << "combination " << combo;
    }
  }
  std::printf("virtual inks: largest directional albedo over the 16 extreme combinations %.3f\n", max_albedo);
}

TEST_F(VirtualInks, WhiteInkRoughensAndColourInksTint) {
  const VirtualInkBrdf bare = inks.brdf({0, 0, 0, 0}), white = inks.brdf({0, 0, 0, 255}),
                       red = inks.brdf({255, 0, 0, 0});
  EXPECT_GT(white.alpha, 2.5 * bare.alpha);
  EXPECT_GT(white.diffuse.minCoeff(), 5 * bare.diffuse.maxCoeff());
  EXPECT_LT(white.specular.maxCoeff(), 0.5 * bare.specular.maxCoeff());
  const Vec3 wi = from_spherical(0.3, 0.0), wo = from_spherical(0.3, kPi);
  const Rgb r = red.eval(wi, wo);
  EXPECT_GT(r[0], 2 * r[1]);
  EXPECT_GT(r[0], 2 * r[2]);
}

TEST_F(VirtualInks, AreSmoothInTheInkAmounts) {
  const Vec3 wi = from_spherical(0.4, 0.1), wo = from_spherical(0.5, 2.9);
  for (double base : {0.0, 0.3, 0.7}) {
    const Rgb a = inks.brdf_continuous({base, 0.2, 0.4, base}).eval(wi, wo);
    const Rgb b = inks.brdf_continuous({base + 1e-4, 0.2, 0.4, base + 1e-4}).eval(wi, wo);
    EXPECT_LT(test::rel_diff(a, b), 1e-3);
  }
}

}  // namespace
}  // namespace biscale::capture
