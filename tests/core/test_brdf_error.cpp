#include <gtest/gtest.h>

#include "../common/test_util.hpp"
#include "biscale/core/brdf_error.hpp"

namespace biscale {
namespace {

const CookTorrance kGlossy{Rgb(0.05, 0.1, 0.2), Rgb(0.9, 0.8, 0.7), 0.15, 0.95};
const GgxMicrofacet kRough{Rgb(0.3, 0.2, 0.1), Rgb(0.5, 0.5, 0.5), 0.4, 0.2};

TEST(BrdfError, IsZeroForIdenticalBrdfs) {
  const AngularDomain d = AngularDomain::paper();
  EXPECT_EQ(relative_brdf_error(Brdf(kGlossy), Brdf(kGlossy), d), 0.0);
}

TEST(BrdfError, ScaleBehaviourIsAsDocumented) {
  const AngularDomain d = AngularDomain::from_grid({6, 24});
  const BrdfSamples a = sample_brdf(Brdf(kGlossy), d), b = sample_brdf(Brdf(kRough), d);
  for (double s : {0.0, 0.5, 0.9, 1.3, 3.0})
    EXPECT_NEAR(relative_brdf_error(a, BrdfSamples(s * a), d), std::abs(1 - s), 1e-12);
  const double e = relative_brdf_error(a, b, d);
  EXPECT_NEAR(relative_brdf_error(BrdfSamples(2.5 * a), BrdfSamples(2.5 * b), d), e, 1e-12);
  EXPECT_NE(relative_brdf_error(b, a, d), e);  // relative to the target
}

TEST(BrdfError, MatchesAHandComputationOnATinyGrid) {
  // A 1 x 2 grid: two directions at theta = pi/4, phi = pi/2 and 3pi/2, each
  // with solid angle (cos 0 - cos pi/2) * pi = pi; four (wi, wo) pairs.
  const AngularDomain d = AngularDomain::from_grid({1, 2});
  const Vec3 w[2] = {from_spherical(kPi / 4, kPi / 2), from_spherical(kPi / 4, 3 * kPi / 2)};
  double num = 0.0, den = 0.0;
  for (const Vec3& wo : w)
    for (const Vec3& wi : w) {
      const Rgb ft = kGlossy.eval(wi, wo) * std::cos(kPi / 4);
      const Rgb fa = kRough.eval(wi, wo) * std::cos(kPi / 4);
      num += kPi * kPi * (ft - fa).square().sum();
      den += kPi * kPi * ft.square().sum();
    }
  EXPECT_NEAR(relative_brdf_error(Brdf(kGlossy), Brdf(kRough), d), std::sqrt(num / den), 1e-12);
}

TEST(BrdfError, IncludesTheCosineFactor) {
  // Two Lambertians that differ only near grazing light are closer than
  // their raw difference suggests, because the cosine factor damps grazing.
  const AngularDomain d = AngularDomain::from_grid({10, 40});
  const BrdfSamples t = sample_brdf(Brdf(Lambertian{Rgb(0.5, 0.5, 0.5)}), d);
  for (std::size_t o = 0; o < d.outgoing.size(); ++o)
    for (std::size_t i = 0; i < d.incident.size(); ++i)
      EXPECT_NEAR(t(o * d.incident.size() + i, 0), 0.5 / kPi * d.incident.directions[i].z(), 1e-15);
}

}  // namespace
}  // namespace biscale

namespace biscale {
namespace {

TEST(BrdfError, IsotropicReductionGivesThePaperDomainsErrorExactly) {
  const AngularDomain full = AngularDomain::paper();
  const AngularDomain reduced = AngularDomain::isotropic_reduction(ThetaPhiGrid::paper());
  EXPECT_EQ(reduced.pair_count(), 10u * 10u * 21u);
  double total = 0.0;
  for (std::size_t i = 0; i < reduced.incident.size(); ++i)
    for (std::size_t o = 0; o < reduced.outgoing.size(); ++o) total += reduced.pair_weight(i, o);
  EXPECT_NEAR(total, 4 * kPi * kPi, 1e-9);  // (2 pi)^2, as the full grid
  const CookTorrance a{Rgb(0.05, 0.1, 0.2), Rgb(0.9, 0.8, 0.7), 0.15, 0.95};
  const GgxMicrofacet b{Rgb(0.3, 0.2, 0.1), Rgb(0.5, 0.5, 0.5), 0.3, 0.3};
  const double e_full = relative_brdf_error(Brdf(a), Brdf(b), full);
  EXPECT_NEAR(relative_brdf_error(Brdf(a), Brdf(b), reduced), e_full, 1e-9 * e_full);
  // Odd grids (no mirrored phi = pi) too.
  const ThetaPhiGrid odd{7, 25};
  EXPECT_NEAR(relative_brdf_error(Brdf(b), Brdf(a), AngularDomain::isotropic_reduction(odd)),
              relative_brdf_error(Brdf(b), Brdf(a), AngularDomain::from_grid(odd)), 1e-9);
}

}  // namespace
}  // namespace biscale
