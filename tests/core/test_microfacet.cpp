#include <gtest/gtest.h>

#include "../common/test_util.hpp"
#include "biscale/core/microfacet.hpp"

namespace biscale {
namespace {

// Integrates g(h) over the hemisphere of micro-normals with a quadrature in
// slope space that resolves arbitrarily narrow lobes: h has slope r = tan(theta)
// and azimuth phi, r = scale * x / (1 - x) maps x in [0, 1) onto [0, inf), and
// dw = r (1 + r^2)^(-3/2) dr dphi. Simpson in x, midpoint (spectral for
// periodic integrands) in phi.
template <typename F>
double integrate_micro_normals(const F& g, double scale, int nx = 20000, int nphi = 720) {
  double total = 0.0;
  for (int ip = 0; ip < nphi; ++ip) {
    const double phi = (ip + 0.5) * 2.0 * kPi / nphi;
    const double c = std::cos(phi), s = std::sin(phi);
    double sum = 0.0;
    for (int ix = 0; ix < nx; ++ix) {  // x = 1 contributes nothing
      const double x = double(ix) / nx;
      const double r = scale * x / (1.0 - x);
      const double dr_dx = scale / ((1.0 - x) * (1.0 - x));
      const double q = 1.0 / std::sqrt(1.0 + r * r);
      const Vec3 h(r * c * q, r * s * q, q);
      const double f = g(h) * r * q * q * q * dr_dx;
      sum += f * (ix == 0 ? 1.0 : (ix % 2 ? 4.0 : 2.0));
    }
    total += sum / (3.0 * nx);
  }
  return total * 2.0 * kPi / nphi;
}

// Textbook forms in spherical coordinates (Walter et al. 2007; Heitz 2014),
// written independently of the library's Cartesian ones.
double beckmann_textbook(double theta, double phi, double ax, double ay) {
  const double t2 = std::tan(theta) * std::tan(theta);
  const double c4 = std::pow(std::cos(theta), 4);
  const double e = t2 * (std::cos(phi) * std::cos(phi) / (ax * ax) + std::sin(phi) * std::sin(phi) / (ay * ay));
  return std::exp(-e) / (kPi * ax * ay * c4);
}
double ggx_textbook(double theta, double phi, double ax, double ay) {
  const double t2 = std::tan(theta) * std::tan(theta);
  const double c4 = std::pow(std::cos(theta), 4);
  const double e = t2 * (std::cos(phi) * std::cos(phi) / (ax * ax) + std::sin(phi) * std::sin(phi) / (ay * ay));
  return 1.0 / (kPi * ax * ay * c4 * (1.0 + e) * (1.0 + e));
}

struct AlphaPair {
  double ax, ay;
};
const AlphaPair kAlphas[] = {{0.01, 0.01}, {0.03, 0.03}, {0.1, 0.1}, {0.3, 0.3}, {1.0, 1.0},
                             {0.01, 0.05}, {0.1, 0.3},   {0.5, 1.0}, {1.0, 0.2}};

TEST(Microfacet, BeckmannIsNormalized) {
  for (const auto& a : kAlphas) {
    const BeckmannDistribution d(a.ax, a.ay);
    const double integral =
        integrate_micro_normals([&](const Vec3& h) { return d.D(h) * h.z(); }, std::min(a.ax, a.ay));
    EXPECT_NEAR(integral, 1.0, 1e-4) << "alpha = (" << a.ax << ", " << a.ay << ")";
  }
}

TEST(Microfacet, GgxIsNormalized) {
  for (const auto& a : kAlphas) {
    const GgxDistribution d(a.ax, a.ay);
    const double integral =
        integrate_micro_normals([&](const Vec3& h) { return d.D(h) * h.z(); }, std::min(a.ax, a.ay));
    EXPECT_NEAR(integral, 1.0, 1e-4) << "alpha = (" << a.ax << ", " << a.ay << ")";
  }
}

TEST(Microfacet, ReferenceValuesAtTheNormal) {
  EXPECT_NEAR(BeckmannDistribution(0.1).D(Vec3::UnitZ()), 31.8309886, 1e-6);
  EXPECT_NEAR(BeckmannDistribution(0.1, 0.3).D(Vec3::UnitZ()), 10.6103295, 1e-6);
  EXPECT_NEAR(GgxDistribution(0.1).D(Vec3::UnitZ()), 31.8309886, 1e-6);
  EXPECT_NEAR(GgxDistribution(0.1, 0.3).D(Vec3::UnitZ()), 10.6103295, 1e-6);
}

TEST(Microfacet, MatchesTextbookFormsEverywhere) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ua(0.02, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const double ax = ua(rng), ay = ua(rng);
    const Vec3 h = test::random_upper(rng, 0.05);
    const Spherical s = to_spherical(h);
    const double tb = beckmann_textbook(s.theta, s.phi, ax, ay);
    if (tb > 1e-200)
      EXPECT_NEAR(BeckmannDistribution(ax, ay).D(h) / tb, 1.0, 1e-10);
    else
      EXPECT_LT(BeckmannDistribution(ax, ay).D(h), 1e-190);  // both underflow
    EXPECT_NEAR(GgxDistribution(ax, ay).D(h) / ggx_textbook(s.theta, s.phi, ax, ay), 1.0, 1e-10);
  }
  EXPECT_EQ(BeckmannDistribution(0.3).D(Vec3(0, 1, 0)), 0.0);
  EXPECT_EQ(GgxDistribution(0.3).D(Vec3(0, 0, -1)), 0.0);
}

TEST(Microfacet, SmithG1IsWithinUnitInterval) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> ua(0.001, 2.0);
  for (int k = 0; k < 5000; ++k) {
    const double ax = ua(rng), ay = ua(rng);
    const Vec3 w = test::random_upper(rng, 1e-4);
    for (double g : {BeckmannDistribution(ax, ay).G1(w), GgxDistribution(ax, ay).G1(w)}) {
      EXPECT_GE(g, 0.0);
      EXPECT_LE(g, 1.0);
    }
  }
  EXPECT_DOUBLE_EQ(BeckmannDistribution(0.5).G1(Vec3::UnitZ()), 1.0);
  EXPECT_DOUBLE_EQ(GgxDistribution(0.5).G1(Vec3::UnitZ()), 1.0);
  EXPECT_LT(GgxDistribution(0.5).G1(from_spherical(1.5, 0.0)), 0.3);
}

// Smith's G1 is exactly the factor that makes the visible micro-normals'
// projected area equal the macro surface's: int G1(wo) <wo.h>+ D(h) dh = cos(theta_o).
TEST(Microfacet, SmithG1ConservesProjectedArea) {
  const AlphaPair alphas[] = {{0.2, 0.2}, {0.5, 0.5}, {0.2, 0.6}};
  for (const auto& a : alphas)
    for (double theta_o : {0.0, 0.7, 1.2}) {
      const Vec3 wo = from_spherical(theta_o, 0.4);
      const BeckmannDistribution b(a.ax, a.ay);
      const GgxDistribution g(a.ax, a.ay);
      const double ib = integrate_micro_normals(
          [&](const Vec3& h) { return b.G1(wo) * std::max(0.0, wo.dot(h)) * b.D(h); }, std::min(a.ax, a.ay));
      const double ig = integrate_micro_normals(
          [&](const Vec3& h) { return g.G1(wo) * std::max(0.0, wo.dot(h)) * g.D(h); }, std::min(a.ax, a.ay));
      EXPECT_NEAR(ib, std::cos(theta_o), 2e-3) << "Beckmann " << a.ax << "," << a.ay << " theta_o " << theta_o;
      EXPECT_NEAR(ig, std::cos(theta_o), 2e-3) << "GGX " << a.ax << "," << a.ay << " theta_o " << theta_o;
    }
}

TEST(Microfacet, SchlickFresnel) {
  EXPECT_DOUBLE_EQ(schlick_fresnel(0.04, 1.0), 0.04);
  EXPECT_DOUBLE_EQ(schlick_fresnel(0.04, 0.0), 1.0);
  EXPECT_NEAR(schlick_fresnel(0.5, 0.5), 0.5 + 0.5 / 32.0, 1e-15);
}

}  // namespace
}  // namespace biscale
