#include <gtest/gtest.h>

#include <cmath>

#include "biscale/core/designed_svbrdf.hpp"
#include "biscale/core/error.hpp"

namespace biscale {
namespace {

const SvbrdfParameterMaps& maps(const Svbrdf& s) { return std::get<SvbrdfParameterMaps>(s.reflectance); }

TEST(DesignedSvbrdf, TheMedallionIsBrushedAlongSwirlingTangentsUnderBumps) {
  BrushedMedallionOptions o;
  o.width = 80;
  o.height = 60;
  const Svbrdf s = brushed_medallion(o);
  ASSERT_EQ(s.pixel_count(), 80u * 60u);
  int metal = 0;
  double steepest = 0.0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const std::size_t p = std::size_t(y) * 80 + std::size_t(x);
      const float ax = maps(s).values[p * 8 + 6], ay = maps(s).values[p * 8 + 7];
      const double u = (x + 0.5 - 40.0) / 60.0, v = (y + 0.5 - 30.0) / 60.0, rho = std::hypot(u, v);
      const Eigen::Vector3d n = s.normals[p].cast<double>(), t = s.tangents[p].cast<double>();
      steepest = std::max(steepest, std::acos(n.z()) * 180.0 / kPi);
      EXPECT_NEAR(t.dot(n), 0.0, 1e-6);
      if (rho <= o.radius) {
        ++metal;
        EXPECT_FLOAT_EQ(ax, float(o.alpha_along));
        EXPECT_FLOAT_EQ(ay, float(o.alpha_across));
        // The tangent, seen from above, is the circle's direction turned by
        // the swirl at this radius.
        const double want = std::atan2(v, u) + 0.5 * kPi + o.swirl_rad * rho / o.radius;
        const double got = std::atan2(t.y(), t.x());
        EXPECT_NEAR(std::remainder(got - want, 2 * kPi), 0.0, 0.03) << x << ", " << y;
      } else {
        EXPECT_EQ(ax, ay);
        EXPECT_GT(t.x(), 0.98);
      }
    }
  // The medallion's area, and the bumps' steepest tilt (sampled).
  EXPECT_NEAR(metal, kPi * std::pow(o.radius * 60.0, 2), 0.02 * metal);
  EXPECT_LE(steepest, o.bump_deg + 1e-4);
  EXPECT_GT(steepest, 0.95 * o.bump_deg);
  EXPECT_EQ(s.provenance["bumps"], o.bumps);
}

TEST(DesignedSvbrdf, TheBundledSampleIsTheDesign) {
  // samples/svbrdf/medallion was written by 'biscale svbrdf design' with
  // its defaults: the generator still makes it, value for value.
  const Svbrdf bundled = read_svbrdf(BISCALE_SAMPLES_DIR "/svbrdf/medallion");
  const Svbrdf design = brushed_medallion({});
  ASSERT_EQ(bundled.width, design.width);
  ASSERT_EQ(bundled.height, design.height);
  EXPECT_EQ(maps(bundled).values, maps(design).values);
  for (std::size_t p = 0; p < design.pixel_count(); ++p) {
    EXPECT_LT((bundled.normals[p] - design.normals[p]).norm(), 1e-6f) << p;
    EXPECT_LT((bundled.tangents[p] - design.tangents[p]).norm(), 1e-6f) << p;
  }
}

TEST(DesignedSvbrdf, BadOptionsAreRefused) {
  using Edit = void (*)(BrushedMedallionOptions&);
  for (const Edit bad :
       {Edit([](BrushedMedallionOptions& o) { o.width = 0; }), Edit([](BrushedMedallionOptions& o) { o.radius = 0.7; }),
        Edit([](BrushedMedallionOptions& o) { o.alpha_along = 0.0; }),
        Edit([](BrushedMedallionOptions& o) { o.bump_deg = 60.0; }),
        Edit([](BrushedMedallionOptions& o) { o.swirl_rad = std::nan(""); })}) {
    BrushedMedallionOptions o;
    bad(o);
    EXPECT_THROW(brushed_medallion(o), Error);
  }
}

}  // namespace
}  // namespace biscale
