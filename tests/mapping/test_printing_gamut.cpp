#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <limits>
#include <random>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/printing_gamut.hpp"

namespace biscale::mapping {
namespace {

using namespace test;

WeightNormalEquations flat_equations(const BrdfSamples& target, const AngularDomain& domain) {
  const HeightField flat = HeightField::flat({});
  return weight_normal_equations(flat, FacetVisibility(flat, domain, {4}), domain, basis(), target);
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

TEST(FacetWeights, SharedEquationsAreTheFullOnesOnEqualFacets) {
  const BiscalePatch material = random_material(4);
  const AngularDomain domain = AngularDomain::from_grid({4, 8});
  const BrdfSamples target = sample_brdf(Brdf(CookTorrance{}), domain);
  const WeightNormalEquations full =
      weight_normal_equations(material.field, FacetVisibility(material.field, domain, {4}), domain, basis(), target);
  const WeightNormalEquations shared = shared_facet_equations(full, int(basis().size()));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 0.3);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd v(Eigen::Index(basis().size()));
    for (double& x : v) x = u(rng);
    EXPECT_NEAR(weights_error(shared, v), weights_error(full, v.replicate(material.field.facet_count(), 1)), 1e-12);
  }
  EXPECT_THROW(shared_facet_equations(full, 7), Error);
}

TEST(BrdfMapping, OneBrdfKeepsEveryFacetsWeightsEqual) {
  BrdfMappingOptions o = quick_options();
  o.one_brdf = true;
  const MappingDomains d(o);
  const BrdfMappingResult r = map_brdf(
      sample_target(Brdf(CookTorrance{Rgb::Constant(0.05), Rgb::Constant(0.4), 0.6, 0.661}), d), basis(), o, d);
  for (Eigen::Index f = 1; f < r.patch.weights.rows(); ++f)
    EXPECT_EQ((r.patch.weights.row(f) - r.patch.weights.row(0)).norm(), 0.0) << "facet " << f;
  EXPECT_GT(r.patch.field.max_height() - r.patch.field.min_height(), 0.0);  // heights alone shape the lobe
  EXPECT_LE(r.fit_error, r.initial_error);
}

TEST(PrintingGamut, AreasCountTheTargetsBelowTheBoundOnAnyThreads) {
  PrintingGamutOptions o;
  o.roughness = {0.3, 0.6};
  o.albedo = {0.1};
  o.mapping = quick_options();
  o.bound = 0.5;
  const auto run = [&](int threads) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    return printing_gamut(sample_gamut(), o);
  };
  const PrintingGamut a = run(2), b = run(1);
  ASSERT_EQ(a.targets.size(), 2u);
  for (std::size_t t = 0; t < 2; ++t) {
    EXPECT_EQ(a.targets[t].error, b.targets[t].error);
    std::printf("roughness %.2f: inks %.2f%%, heights %.2f%%, bi-scale %.2f%%\n", a.targets[t].roughness,
                100 * a.targets[t].error[0], 100 * a.targets[t].error[1], 100 * a.targets[t].error[2]);
  }
  for (std::size_t m = 0; m < 3; ++m) {
    int below = 0;
    for (const auto& t : a.targets) below += t.error[m] < o.bound;
    EXPECT_EQ(a.reproduced[m], below);
    EXPECT_DOUBLE_EQ(a.area[m], below * 0.3 * 1.0);  // one albedo: its cell is 1 high
  }
  o.roughness = {0.1, 0.2, 0.4};
  EXPECT_THROW(printing_gamut(sample_gamut(), o), Error);
  o.roughness = {0.2};
  o.albedo = {0.9};  // above f0: ks beyond 1
  EXPECT_THROW(printing_gamut(sample_gamut(), o), Error);
}

}  // namespace
}  // namespace biscale::mapping
