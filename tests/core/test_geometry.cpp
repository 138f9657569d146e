#include <gtest/gtest.h>

#include <numeric>

#include "../common/test_util.hpp"
#include "biscale/core/angular_domain.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/geometry.hpp"

namespace biscale {
namespace {

TEST(Geometry, SphericalRoundTrip) {
  std::mt19937 rng(1);
  for (int k = 0; k < 1000; ++k) {
    const Vec3 v = test::random_upper(rng, 0.0);
    const Spherical s = to_spherical(v);
    EXPECT_NEAR((from_spherical(s) - v).norm(), 0.0, 1e-12);
    EXPECT_GE(s.theta, 0.0);
    EXPECT_LE(s.theta, kPi / 2 + 1e-12);
  }
  EXPECT_NEAR((from_spherical(0.5 * kPi, 0.5 * kPi) - Vec3::UnitY()).norm(), 0.0, 1e-15);
  EXPECT_NEAR(to_spherical(Vec3(0, 0, 1)).theta, 0.0, 1e-15);
  EXPECT_NEAR(to_spherical(Vec3(1e-9, 0, 1)).theta, 1e-9, 1e-20);  // precise near the pole
}

TEST(Geometry, ShadingFrameIsRightHandedAndOrthonormal) {
  std::mt19937 rng(2);
  for (int k = 0; k < 200; ++k) {
    const Vec3 n = test::random_upper(rng);
    const Vec3 t = test::random_upper(rng, -1.0);  // any, not orthogonal
    if (std::abs(t.normalized().dot(n)) > 0.99) continue;
    const ShadingFrame f = ShadingFrame::from_normal_tangent(n, t);
    const Mat3& r = f.local_to_world();
    EXPECT_NEAR((r.transpose() * r - Mat3::Identity()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    EXPECT_NEAR((f.normal() - n).norm(), 0.0, 1e-12);
    EXPECT_NEAR(f.tangent().dot(n), 0.0, 1e-12);
    EXPECT_GT(f.tangent().dot(t), 0.0);  // keeps the tangent's direction
    EXPECT_NEAR((f.tangent().cross(f.bitangent()) - f.normal()).norm(), 0.0, 1e-12);
    const Vec3 v = test::random_upper(rng, -1.0);
    EXPECT_NEAR((f.to_world(f.to_local(v)) - v).norm(), 0.0, 1e-12);
    EXPECT_NEAR(f.to_local(n).z(), 1.0, 1e-12);
  }
}

TEST(Geometry, ShadingFrameRejectsDegenerateInput) {
  EXPECT_THROW(ShadingFrame::from_normal_tangent(Vec3::Zero(), Vec3::UnitX()), Error);
  EXPECT_THROW(ShadingFrame::from_normal_tangent(Vec3::UnitZ(), Vec3(0, 0, 2)), Error);
}

TEST(Geometry, RotationAboutFollowsRightHandRule) {
  const Mat3 r = rotation_about(Vec3::UnitZ(), kPi / 2);
  EXPECT_NEAR((r * Vec3::UnitX() - Vec3::UnitY()).norm(), 0.0, 1e-15);
}

TEST(AngularDomain, PaperResolution) {
  const AngularDomain d = AngularDomain::paper();
  EXPECT_EQ(d.incident.size(), 400u);
  EXPECT_EQ(d.outgoing.size(), 400u);
  EXPECT_EQ(d.pair_count(), 160000u);
  const double total = std::accumulate(d.incident.weights.begin(), d.incident.weights.end(), 0.0);
  EXPECT_NEAR(total, 2.0 * kPi, 1e-12);  // exact cell solid angles
  for (const Vec3& v : d.incident.directions) {
    EXPECT_NEAR(v.norm(), 1.0, 1e-12);
    EXPECT_GT(v.z(), 0.0);
  }
}

TEST(AngularDomain, ThetaPhiGridLayout) {
  const ThetaPhiGrid g{3, 8};
  EXPECT_EQ(g.size(), 24);
  EXPECT_NEAR(g.theta(0), kPi / 12, 1e-15);
  EXPECT_NEAR(g.phi(7), 2 * kPi * 7.5 / 8, 1e-15);
  EXPECT_NEAR((g.direction(g.index(1, 2)) - from_spherical(g.theta(1), g.phi(2))).norm(), 0.0, 1e-15);
  // Weights of the rows: cos(t0) - cos(t1) times the phi step.
  EXPECT_NEAR(g.solid_angle(2), (std::cos(kPi / 3) - 0.0) * (2 * kPi / 8), 1e-15);
  EXPECT_THROW((ThetaPhiGrid{0, 8}.validate("test")), Error);
}

}  // namespace
}  // namespace biscale
