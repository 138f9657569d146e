#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/ink_assignment.hpp"
#include "biscale/mapping/shared_weights.hpp"

namespace biscale::mapping {
namespace {

using namespace test;

double rel_diff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / b.norm(); }

Brdf ggx(double ax, double ay, Rgb kd = Rgb(0.3, 0.15, 0.05)) {
  GgxMicrofacet m;
  m.kd = kd;
  m.f0 = Rgb::Constant(0.6);
  m.alpha_x = ax;
  m.alpha_y = ay;
  return m;
}

TEST(PairClasses, IsotropicClassesHoldEqualValuesOfAnIsotropicBrdf) {
  const ThetaPhiGrid grid{4, 10};
  const AngularDomain domain = AngularDomain::from_grid(grid);
  const PairClasses c = PairClasses::isotropic(grid);
  EXPECT_EQ(c.count(), 4u * 4u * 6u);
  EXPECT_NEAR(c.weight.sum(), 4 * kPi * kPi, 1e-9);  // (2 pi)^2
  const Brdf brdf = ggx(0.3, 0.3);
  const BrdfSamples all = sample_brdf(brdf, domain), classes = sample_classes(brdf, domain, c);
  for (std::size_t p = 0; p < domain.pair_count(); ++p)
    EXPECT_LT((all.row(Eigen::Index(p)) - classes.row(c.of_pair[p])).matrix().norm(),
              1e-12 * (1.0 + all.row(Eigen::Index(p)).matrix().norm()))
        << "pair " << p;
  const PairClasses id = PairClasses::identity(domain);
  EXPECT_EQ(id.count(), domain.pair_count());
}

// The shared design's normal equations are weight_normal_equations' exactly,
// for an isotropic target on the isotropic classes and for an anisotropic one
// on every pair.
TEST(SharedWeightDesign, EqualsTheNormalEquationsOfTheWholeDomain) {
  const ThetaPhiGrid grid{5, 12};
  const AngularDomain domain = AngularDomain::from_grid(grid);
  const BiscalePatch patch = random_material(21);
  const FacetVisibility vis(patch.field, domain, {6});
  for (const bool isotropic : {true, false}) {
    const Brdf target = isotropic ? ggx(0.25, 0.25) : ggx(0.1, 0.4);
    ASSERT_EQ(target.isotropic(), isotropic);
    const SharedWeightDesign design(patch.field, vis, domain, basis(),
                                    isotropic ? PairClasses::isotropic(grid) : PairClasses::identity(domain));
    const WeightNormalEquations shared = design.equations(sample_classes(target, domain, design.classes()));
    const WeightNormalEquations full =
        weight_normal_equations(patch.field, vis, domain, basis(), sample_brdf(target, domain));
    EXPECT_LT(rel_diff(shared.gram, full.gram), 1e-13);
    EXPECT_LT(rel_diff(shared.rhs, full.rhs), 1e-12) << (isotropic ? "isotropic" : "anisotropic");
    EXPECT_NEAR(shared.norm2, full.norm2, 1e-12 * full.norm2);
    // A warm-started refit reaches the exact solve's error.
    const FacetWeights exact = solve_facet_weights(full, int(basis().size()));
    const SharedRefit refit = refit_weights(design, shared, patch.weights.transpose().reshaped(), 1e-12);
    EXPECT_NEAR(refit.error, exact.error, 1e-6);
    EXPECT_THROW(design.equations(BrdfSamples::Zero(3, 3)), Error);
  }
}

// A design rebuilt in place for another height field (in the memory of the
// last, or resized for other classes) is the fresh design of that field.
TEST(SharedWeightDesign, RebuiltInPlaceEqualsAFreshDesign) {
  const ThetaPhiGrid grid{5, 12};
  const AngularDomain domain = AngularDomain::from_grid(grid);
  const BiscalePatch a = random_material(23), b = random_material(24);
  const FacetVisibility vis_a(a.field, domain, {6}), vis_b(b.field, domain, {6});
  const Brdf target = ggx(0.1, 0.4);
  SharedWeightDesign design(a.field, vis_a, domain, basis(), PairClasses::identity(domain));
  const WeightNormalEquations of_a = design.equations(sample_classes(target, domain, design.classes()));
  for (const bool isotropic : {false, true}) {
    const auto classes = [&] { return isotropic ? PairClasses::isotropic(grid) : PairClasses::identity(domain); };
    design.rebuild(b.field, vis_b, domain, basis(), classes());
    const SharedWeightDesign fresh(b.field, vis_b, domain, basis(), classes());
    const WeightNormalEquations rebuilt = design.equations(sample_classes(target, domain, design.classes()));
    const WeightNormalEquations want = fresh.equations(sample_classes(target, domain, fresh.classes()));
    EXPECT_EQ(design.classes().count(), fresh.classes().count());
    EXPECT_EQ((rebuilt.gram - want.gram).norm(), 0.0) << (isotropic ? "isotropic" : "every pair");
    EXPECT_EQ((rebuilt.rhs - want.rhs).norm(), 0.0) << (isotropic ? "isotropic" : "every pair");
    EXPECT_EQ(rebuilt.norm2, want.norm2);
    EXPECT_EQ(design.shared_gram().lipschitz(), fresh.shared_gram().lipschitz());
    EXPECT_GT((rebuilt.rhs - of_a.rhs).norm(), 1e-6 * want.rhs.norm());  // b's design, not a's
  }
}

// On the paper's grid: the shared design serves a member in milliseconds (printed, not asserted).
TEST(SharedWeightDesign, PaperGridMemberRefit) {
  const AngularDomain domain = AngularDomain::paper();
  const BiscalePatch patch = random_material(22);
  const FacetVisibility vis(patch.field, domain, {16});
  const SharedWeightDesign design(patch.field, vis, domain, basis(), PairClasses::isotropic(ThetaPhiGrid::paper()));
  const Brdf target = ggx(0.2, 0.2, Rgb(0.1, 0.2, 0.3));
  const auto t0 = std::chrono::steady_clock::now();
  const WeightNormalEquations eq = design.equations(sample_classes(target, domain, design.classes()));
  const auto t1 = std::chrono::steady_clock::now();
  const SharedRefit refit = refit_weights(design, eq, patch.weights.transpose().reshaped(), 1e-9);
  const auto t2 = std::chrono::steady_clock::now();
  const PrintableWeights printed = printable_weights(eq, refit.weights, sample_gamut());
  const auto t3 = std::chrono::steady_clock::now();
  const WeightNormalEquations full =
      weight_normal_equations(patch.field, vis, domain, basis(), sample_brdf(target, domain));
  EXPECT_NEAR(weights_error(full, refit.weights), refit.error, 1e-9);
  const auto ms = [](auto a, auto b) { return 1e3 * std::chrono::duration<double>(b - a).count(); };
  std::printf(
      "member on %zu classes: equations %.2f ms, refit %.2f ms, inks %.2f ms; error mapped %.2f%%, printed %.2f%%\n",
      design.classes().count(), ms(t0, t1), ms(t1, t2), ms(t2, t3), 100 * refit.error, 100 * printed.error);
}

}  // namespace
}  // namespace biscale::mapping
