#include <gtest/gtest.h>

#include <limits>

#include "../common/mapping_fixtures.hpp"
#include "../common/test_util.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/ink_assignment.hpp"

namespace biscale::mapping {
namespace {

using namespace test;

WeightNormalEquations flat_equations(const BrdfSamples& target, const AngularDomain& domain) {
  const HeightField flat = HeightField::flat({});
  return weight_normal_equations(flat, FacetVisibility(flat, domain, {4}), domain, basis(), target);
}

TEST(InkAssignment, PrintableWeightsQuantizeToTheirOwnInk) {
  const BrdfMappingOptions o = quick_options();
  const MappingDomains domains(o);
  const BiscalePatch patch = random_material(5);
  const MappingTarget target = target_of(patch, domains);
  const InkAssignment a = assign_inks(patch, sample_gamut(), target.error, domains.error, 16);
  for (int f = 0; f < patch.field.facet_count(); ++f) EXPECT_LT(a.facets[std::size_t(f)].error, 1e-9);
  // A patch's error is read off its normal equations (w'Gw - 2w'r + |y|^2,
  // which cancels): its rounding floor is the square root of the machine
  // epsilon, about 1.5e-8, so "exact" is checked at 1e-7 there.
  EXPECT_LT(a.error_before, 1e-7);
  EXPECT_LT(a.error_after, 1e-7);
  // Weights no ink prints are moved to the nearest printable combination.
  BiscalePatch off = patch;
  off.weights.setConstant(1.0 / 6.0);
  off.weights.col(0) *= 3.0;
  const InkAssignment q = assign_inks(off, sample_gamut(), target.error, domains.error, 8);
  EXPECT_GT(q.facets[0].error, 0.0);
  std::printf("off-gamut facets: lookup error %.2f%%; patch error %.2f%% before, %.2f%% after quantization\n",
              100 * q.facets[0].error, 100 * q.error_before, 100 * q.error_after);
}

TEST(InkAssignment, OneInkIsTheTablesBestEntry) {
  // On a flat patch the effective BRDF of one ink everywhere is the ink's
  // own mixture: check the choice against every entry of the table, each
  // mixture summed from the basis' samples (not the normal equations).
  const AngularDomain domain = AngularDomain::from_grid({4, 8});
  const Brdf target_brdf = CookTorrance{Rgb(0.05, 0.08, 0.03), Rgb::Constant(0.3), 0.35, 0.661};
  const BrdfSamples target = sample_brdf(target_brdf, domain);
  const PrintableWeights one = one_ink_weights(flat_equations(target, domain), sample_gamut());
  std::vector<BrdfSamples> terms;
  for (const CookTorrance& b : basis()) terms.push_back(sample_brdf(Brdf(b), domain));
  const Eigen::MatrixXd& table = sample_gamut().lookup_weights();
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index e = 0; e < table.rows(); ++e) {
    BrdfSamples mixture = BrdfSamples::Zero(target.rows(), 3);
    for (std::size_t m = 0; m < terms.size(); ++m) mixture += table(e, Eigen::Index(m)) * terms[m];
    best = std::min(best, relative_brdf_error(target, mixture, domain));
  }
  std::printf("one ink on a flat patch: %.4f%% (the best of %lld entries by direct sums: %.4f%%)\n", 100 * one.error,
              static_cast<long long>(table.rows()), 100 * best);
  EXPECT_NEAR(one.error, best, 1e-9);
  ASSERT_EQ(one.facets.size(), std::size_t(HeightField::flat({}).facet_count()));
  for (const auto& f : one.facets) EXPECT_EQ(f.ink, one.facets.front().ink);
  // An ink's own BRDF is found exactly.
  BrdfSamples ink = BrdfSamples::Zero(target.rows(), 3);
  for (std::size_t m = 0; m < terms.size(); ++m) ink += table(4321, Eigen::Index(m)) * terms[m];
  EXPECT_LT(one_ink_weights(flat_equations(ink, domain), sample_gamut()).error, 1e-6);
}

TEST(PrintableWeights, NeverWorseThanTheNearestInkAndExactOnPrintableWeights) {
  const BrdfMappingOptions o = quick_options();
  const MappingDomains domains(o);
  const BiscalePatch patch = random_material(5);
  const FacetVisibility vis(patch.field, domains.error, {16});  // as target_of's: the target is exact
  const MappingTarget target = target_of(patch, domains);
  const WeightNormalEquations eq = weight_normal_equations(patch.field, vis, domains.error, basis(), target.error);
  // Printable weights stay as they are.
  const Eigen::VectorXd own = patch.weights.transpose().reshaped();
  const PrintableWeights same = printable_weights(eq, own, sample_gamut());
  EXPECT_LT((same.weights - own).norm(), 1e-12);
  // Weights that no ink prints: every other facet black (all zero), the
  // rest the facets' own inks scaled up (off the gamut).
  Eigen::VectorXd off = own;
  const Eigen::Index terms = Eigen::Index(basis().size());
  for (Eigen::Index f = 0; f < patch.field.facet_count(); f += 2) off.segment(f * terms, terms).setZero();
  for (Eigen::Index f = 1; f < patch.field.facet_count(); f += 2) off.segment(f * terms, terms) *= 1.6;
  Eigen::VectorXd nearest(off.size());
  for (Eigen::Index f = 0; f < patch.field.facet_count(); ++f)
    nearest.segment(f * terms, terms) = sample_gamut().lookup().query(off.segment(f * terms, terms)).weights;
  const PrintableWeights p = printable_weights(eq, off, sample_gamut());
  std::printf("mapped %.2f%%, nearest inks %.2f%%, printable weights %.2f%%\n", 100 * weights_error(eq, off),
              100 * weights_error(eq, nearest), 100 * p.error);
  EXPECT_LE(p.error, weights_error(eq, nearest) + 1e-12);
  EXPECT_LT(p.error, 0.5 * weights_error(eq, nearest));
  for (Eigen::Index f = 0; f < patch.field.facet_count(); ++f)
    EXPECT_EQ(p.facets[std::size_t(f)].weights, p.weights.segment(f * terms, terms));
  PrintableOptions bad;
  bad.candidates = 0;
  EXPECT_THROW(printable_weights(eq, off, sample_gamut(), bad), Error);
  for (const double tolerance : {-1e-3, 1.0}) {
    PrintableOptions wrong;
    wrong.tolerance = tolerance;
    EXPECT_NE(biscale::test::error_of([&] { printable_weights(eq, off, sample_gamut(), wrong); }).find("tolerance"),
              std::string::npos);
  }
  // The sweeps stop where one gains less than the tolerance: with none they
  // go on along the same path, so they can only end lower.
  PrintableOptions exhaustive;
  exhaustive.tolerance = 0.0;
  EXPECT_LE(printable_weights(eq, off, sample_gamut(), exhaustive).error, p.error + 1e-15);
}

TEST(PrintableWeights, NeverWorseThanOneInkOnEveryFacet) {
  // A target darker and duller than any ink (the mortar of Bricks102: GGX,
  // kd about 0.03, alpha 0.69): its best weights lie below every ink, their
  // nearest inks are bright ones, and descending from those ends above what
  // the darkest suitable ink on every facet gives.
  const BrdfMappingOptions o = quick_options();
  const MappingDomains domains(o);
  const Brdf dark = GgxMicrofacet{Rgb(0.0334, 0.0273, 0.0087), Rgb::Constant(0.04), 0.69, 0.69};
  const BrdfSamples target = sample_brdf(dark, domains.error);
  for (const std::uint64_t seed : {5, 6, 7}) {
    const BiscalePatch patch = random_material(seed);
    const WeightNormalEquations eq = weight_normal_equations(
        patch.field, FacetVisibility(patch.field, domains.error, {8}), domains.error, basis(), target);
    const FacetWeights mapped = solve_facet_weights(eq, int(basis().size()));
    const PrintableWeights one = one_ink_weights(eq, sample_gamut());
    const PrintableWeights p = printable_weights(eq, mapped.weights, sample_gamut());
    std::printf("heights %llu: mapped %.2f%%, one ink %.2f%%, printable weights %.2f%%\n",
                static_cast<unsigned long long>(seed), 100 * mapped.error, 100 * one.error, 100 * p.error);
    EXPECT_LE(p.error, one.error + 1e-12);
  }
}

TEST(PrintableWeights, StartFromGivenInksWhereTheyBeatTheNearest) {
  const BrdfMappingOptions o = quick_options();
  const MappingDomains domains(o);
  const BiscalePatch patch = random_material(5);
  const FacetVisibility vis(patch.field, domains.error, {16});
  const WeightNormalEquations eq =
      weight_normal_equations(patch.field, vis, domains.error, basis(), target_of(patch, domains).error);
  const Eigen::Index terms = Eigen::Index(basis().size()), facets = patch.field.facet_count();
  const Eigen::VectorXd own = patch.weights.transpose().reshaped();
  std::vector<int> own_inks;
  for (Eigen::Index f = 0; f < facets; ++f)
    own_inks.push_back(sample_gamut().lookup().query(own.segment(f * terms, terms)).entry);
  // Mapped weights far from the patch's own: every facet's scaled up.
  const Eigen::VectorXd off = 1.6 * own;
  const PrintableWeights plain = printable_weights(eq, off, sample_gamut());
  // The patch's own inks are the exact answer: started there, nothing moves.
  PrintableOptions no_sweeps;
  no_sweeps.max_sweeps = 0;
  const PrintableWeights from_own = printable_weights(eq, off, sample_gamut(), no_sweeps, own_inks);
  std::printf("from the nearest inks %.4f%%, from the patch's own inks %.2e\n", 100 * plain.error, from_own.error);
  EXPECT_LT(from_own.error, 1e-7);
  for (Eigen::Index f = 0; f < facets; ++f) EXPECT_EQ(from_own.facets[std::size_t(f)].entry, own_inks[std::size_t(f)]);
  EXPECT_GT(plain.error, 10 * from_own.error);
  // A worse start is not taken: the nearest inks' error still bounds the result.
  Eigen::VectorXd nearest(off.size());
  for (Eigen::Index f = 0; f < facets; ++f)
    nearest.segment(f * terms, terms) = sample_gamut().lookup().query(off.segment(f * terms, terms)).weights;
  const std::vector<int> dark(std::size_t(facets), 0);
  EXPECT_LE(printable_weights(eq, off, sample_gamut(), no_sweeps, dark).error, weights_error(eq, nearest) + 1e-12);
  // Starts that do not fit are refused.
  EXPECT_NE(biscale::test::error_of([&] {
              printable_weights(eq, off, sample_gamut(), {}, std::vector<int>(3, 0));
            }).find("3 starting inks"),
            std::string::npos);
  std::vector<int> outside = own_inks;
  outside[1] = int(sample_gamut().lookup().size());
  EXPECT_NE(biscale::test::error_of([&] {
              printable_weights(eq, off, sample_gamut(), {}, outside);
            }).find("not in the gamut"),
            std::string::npos);
}

}  // namespace
}  // namespace biscale::mapping
