#include <gtest/gtest.h>

#include "../common/test_util.hpp"
#include "biscale/capture/linear_light.hpp"
#include "biscale/capture/virtual_inks.hpp"
#include "biscale/core/brdf_models.hpp"

namespace biscale::capture {
namespace {

LinearLight tube() {
  LinearLight l;
  l.length_mm = 250.0;
  l.diameter_mm = 8.0;
  l.height_mm = 50.0;
  l.radiance = Rgb(1.0, 0.8, 0.6);
  l.axis = Vec3::UnitX();
  return l;
}

// Brute force, written independently: midpoint rule along the tube with the
// solid angle of each element from first principles.
template <typename B>
Rgb brute_force(const B& brdf, const Vec3& p, const Vec3& wo, const LinearLight& l, const Vec3& centre, int n) {
  Rgb sum = Rgb::Zero();
  const double ds = l.length_mm / n;
  for (int k = 0; k < n; ++k) {
    const Vec3 q = centre + (-0.5 * l.length_mm + (k + 0.5) * ds) * l.axis;
    const Vec3 v = q - p;
    const double r = v.norm();
    const Vec3 wi = v / r;
    if (wi.z() <= 0) continue;
    const double solid_angle = l.diameter_mm * ds * wi.cross(l.axis).norm() / (r * r);
    sum += brdf.eval(wi, wo) * wi.z() * solid_angle;
  }
  return sum * l.radiance;
}

TEST(LinearLight, LambertianMatchesTheClosedForm) {
  const LinearLight l = tube();
  const Lambertian white{Rgb(0.7, 0.7, 0.7)};
  const Vec3 wo = from_spherical(0.5, 1.0);
  for (const Vec3& p : {Vec3(10, 0, 0), Vec3(-40, 30, 0), Vec3(100, -60, 0)}) {
    const Vec3 c(20, 10, l.height_mm);
    // Tube along x through c: with x the offset along the tube from p's foot,
    // r^2 = rho^2 + x^2, cos(theta_i) = h / r, sin(a) = rho / r, so
    // L = (albedo / pi) L_e d h rho * integral dx / (rho^2 + x^2)^2.
    const double rho = std::hypot(c.y() - p.y(), l.height_mm);
    auto antiderivative = [&](double x) {
      return x / (2 * rho * rho * (rho * rho + x * x)) + std::atan(x / rho) / (2 * rho * rho * rho);
    };
    const double x0 = c.x() - 0.5 * l.length_mm - p.x(), x1 = c.x() + 0.5 * l.length_mm - p.x();
    const double exact = 0.7 / kPi * l.diameter_mm * l.height_mm * rho * (antiderivative(x1) - antiderivative(x0));
    const Rgb got = linear_light_radiance(white, 1.0, p, wo, l, c, 8);
    EXPECT_NEAR(got[0] / exact, 1.0, 0.005) << "p = " << p.transpose();
    EXPECT_NEAR(got[2] / (exact * 0.6), 1.0, 0.005);
  }
}

TEST(LinearLight, GlossyMatchesBruteForceIntegration) {
  const LinearLight l = tube();
  const VirtualInkBrdf ink{Rgb(0.06, 0.06, 0.04), Rgb(0.95, 0.8, 0.54), 0.195, 0.661, Rgb(0.1, 0.3, 0.5)};
  const CookTorrance sharp{Rgb(0.02, 0.02, 0.02), Rgb(0.9, 0.9, 0.9), 0.05, 0.9};
  const Vec3 camera(56, -150, 300);
  double worst = 0.0;
  for (double py : {0.0, 40.0, 90.0})
    for (double cy : {-60.0, 0.0, 20.0, 40.0, 60.0, 100.0, 150.0}) {
      const Vec3 p(50, py, 0), c(56, cy, l.height_mm);
      const Vec3 wo = (camera - p).normalized();
      const Rgb a = linear_light_radiance(ink, ink.alpha, p, wo, l, c, 8);
      const Rgb b = brute_force(ink, p, wo, l, c, 400000);
      const Rgb s = linear_light_radiance(sharp, sharp.alpha, p, wo, l, c, 8);
      const Rgb t = brute_force(sharp, p, wo, l, c, 400000);
      worst = std::max({worst, test::rel_diff(a, b), test::rel_diff(s, t)});
      EXPECT_LT(test::rel_diff(a, b), 0.005) << "ink, p.y " << py << " light y " << cy;
      EXPECT_LT(test::rel_diff(s, t), 0.005) << "alpha 0.05, p.y " << py << " light y " << cy;
    }
  std::printf("linear light quadrature vs brute force: worst relative difference %.4f%%\n", 100 * worst);
}

}  // namespace
}  // namespace biscale::capture
