#include <gtest/gtest.h>

#include <random>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "biscale/mapping/facet_weights.hpp"

namespace biscale::mapping {
namespace {

using test::directions;
using test::random_periodic;

// A rough red, a sharp white and a blue: three distinct basis BRDFs.
std::vector<CookTorrance> three_inks() {
  return {{Rgb(0.3, 0.1, 0.05), Rgb(0.1, 0.1, 0.1), 0.5, 0.9},
          {Rgb(0.02, 0.02, 0.02), Rgb(0.9, 0.85, 0.8), 0.08, 0.8},
          {Rgb(0.05, 0.2, 0.4), Rgb(0.5, 0.5, 0.6), 0.25, 0.7}};
}

// The weights step of BRDF mapping: a target made by known facet weights on
// a fixed height field is matched again (the weights themselves need not be
// unique), within the bounds w >= 0, sum <= 1 per facet.
TEST(FacetWeights, MatchTargetsMadeFromKnownWeights) {
  const HeightField h = random_periodic(3, 0.14, 0.1, 8);
  const AngularDomain domain = AngularDomain::from_grid({6, 24});
  const FacetVisibility vis(h, domain, {8});
  const std::vector<CookTorrance> basis = three_inks();
  const Eigen::MatrixXd design = effective_brdf_design(h, vis, domain, basis);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd truth(design.cols());
  for (int f = 0; f < h.facet_count(); ++f) {
    const double a = u(rng), b = u(rng), c = u(rng), s = (a + b + c) * (0.8 + 0.4 * u(rng));
    truth.segment<3>(3 * f) = Eigen::Vector3d(a, b, c) / std::max(s, a + b + c);  // sum <= 1, often = 1
  }
  const Eigen::VectorXd made = design * truth;
  const BrdfSamples target = Eigen::Map<const BrdfSamples>(made.data(), made.size() / 3, 3);
  const FacetWeights w = solve_facet_weights(weight_normal_equations(design, target, domain), 3);
  std::printf("facet weights: %d facets x 3 terms matched with relative error %.2e\n", h.facet_count(), w.error);
  EXPECT_LT(w.error, 1e-6);
  for (int f = 0; f < h.facet_count(); ++f) {
    EXPECT_GE(w.weights.segment<3>(3 * f).minCoeff(), 0.0);
    EXPECT_LE(w.weights.segment<3>(3 * f).sum(), 1.0 + 1e-12);
  }
  // A target brighter than any printable facet gets the best bounded answer.
  const FacetWeights bright =
      solve_facet_weights(weight_normal_equations(design, BrdfSamples(3.0 * target), domain), 3);
  EXPECT_GT(bright.error, 0.3);
  for (int f = 0; f < h.facet_count(); ++f) EXPECT_LE(bright.weights.segment<3>(3 * f).sum(), 1.0 + 1e-12);
}

// The normal equations straight from the patch (no design matrix) are the
// design's, and the error of a solution read off them is the core metric's:
// on a symmetric domain (half the pairs, by reciprocity) and on one whose
// outgoing directions differ from its incident ones.
TEST(FacetWeights, NormalEquationsWithoutTheDesignMatrixAreTheDesigns) {
  const HeightField h = random_periodic(3, 0.14, 0.1, 5);
  const std::vector<CookTorrance> basis = three_inks();
  const Brdf lobe(CookTorrance{Rgb(0.2, 0.15, 0.1), Rgb(0.1, 0.1, 0.1), 0.4, 0.85});
  AngularDomain asymmetric = AngularDomain::from_grid({5, 16});
  asymmetric.outgoing = DirectionSet::from_grid({4, 11});
  for (const AngularDomain& domain : {AngularDomain::from_grid({5, 16}), asymmetric}) {
    const FacetVisibility vis(h, domain, {8});
    const BrdfSamples target = sample_brdf(lobe, domain);
    const WeightNormalEquations a =
        weight_normal_equations(effective_brdf_design(h, vis, domain, basis), target, domain);
    const WeightNormalEquations b = weight_normal_equations(h, vis, domain, basis, target);
    const double gram_diff = (a.gram - b.gram).cwiseAbs().maxCoeff() / a.gram.cwiseAbs().maxCoeff();
    const double rhs_diff = (a.rhs - b.rhs).cwiseAbs().maxCoeff() / a.rhs.cwiseAbs().maxCoeff();
    std::printf("normal equations without the design (%s domain): Gram within %.1e, right-hand side within %.1e\n",
                domain.symmetric() ? "symmetric" : "asymmetric", gram_diff, rhs_diff);
    EXPECT_LT(gram_diff, 1e-12);
    EXPECT_LT(rhs_diff, 1e-12);
    EXPECT_NEAR(a.norm2, b.norm2, 1e-12 * a.norm2);
  }
  const AngularDomain domain = AngularDomain::from_grid({5, 16});
  const FacetVisibility vis(h, domain, {8});
  const BrdfSamples target = sample_brdf(lobe, domain);
  const WeightNormalEquations b = weight_normal_equations(h, vis, domain, basis, target);
  const FacetWeights w = solve_facet_weights(b, 3);
  const Eigen::MatrixXd per_facet =
      Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(w.weights.data(), h.facet_count(), 3);
  const double metric = relative_brdf_error(target, effective_brdf(h, vis, domain, basis, per_facet), domain);
  std::printf("weights error %.6f from the normal equations, %.6f by the metric\n", w.error, metric);
  EXPECT_GT(metric, 0.01);  // a single Cook-Torrance lobe is no mixture of these
  EXPECT_NEAR(w.error, metric, 1e-9);
  EXPECT_THROW(solve_facet_weights(b, 4), Error);
}

TEST(FacetWeights, SharedEquationsAreTheFullOnesOnEqualFacets) {
  const BiscalePatch material = test::random_material(4);
  const AngularDomain domain = AngularDomain::from_grid({4, 8});
  const BrdfSamples target = sample_brdf(Brdf(CookTorrance{}), domain);
  const WeightNormalEquations full = weight_normal_equations(
      material.field, FacetVisibility(material.field, domain, {4}), domain, test::basis(), target);
  const WeightNormalEquations shared = shared_facet_equations(full, int(test::basis().size()));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 0.3);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd v(Eigen::Index(test::basis().size()));
    for (double& x : v) x = u(rng);
    EXPECT_NEAR(weights_error(shared, v), weights_error(full, v.replicate(material.field.facet_count(), 1)), 1e-12);
  }
  EXPECT_THROW(shared_facet_equations(full, 7), Error);
}

}  // namespace
}  // namespace biscale::mapping
