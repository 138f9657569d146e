#include <gtest/gtest.h>

#include <random>

#include "../common/mapping_fixtures.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "height_step.hpp"

namespace biscale::mapping {
namespace {

// The analytic gradient of the height step against central differences of
// its own objective, on a shadowing patch, with and without the limit
// penalty active, and on a patch tilted by a ramp (shading-frame mapping).
TEST(HeightStep, AnalyticGradientMatchesDifferences) {
  const gamut::Gamut& g = test::sample_gamut();
  const std::span<const CookTorrance> basis = g.data().basis;
  const PatchGeometry geometry{5, 0.14};
  const AngularDomain domain = AngularDomain::from_grid({5, 12});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Cells split along both diagonals, as a turned patch's may be.
  std::vector<Diagonal> diagonals;
  for (int c = 0; c < geometry.n_h * geometry.n_h; ++c) diagonals.push_back(c % 3 == 0 ? Diagonal::falling : Diagonal::rising);
  const HeightField cells(geometry, std::vector<double>(36, 0.0), diagonals);
  const auto random_patch = [&](double amplitude) {
    std::vector<double> free(std::size_t(geometry.n_h * geometry.n_h - 1));
    for (double& h : free) h = amplitude * u(rng);
    const HeightField field = detail::field_from(cells, free);
    Eigen::MatrixXd weights(field.facet_count(), Eigen::Index(basis.size()));
    for (int f = 0; f < field.facet_count(); ++f)
      weights.row(f) = g.lookup_weights().row(Eigen::Index(u(rng) * double(g.lookup_weights().rows() - 1)));
    return std::pair{free, weights};
  };
  const auto [target_free, target_weights] = random_patch(0.08);
  const HeightField target_field = detail::field_from(cells, target_free);
  const BrdfSamples target =
      effective_brdf(target_field, FacetVisibility(target_field, domain, {6}), domain, basis, target_weights);

  ManufacturingLimits loose, tight;
  tight.max_height_range_mm = 0.05;
  tight.max_slope_rad = 0.35;
  for (const auto& [limited, ramp] : {std::pair{false, Ramp{}}, std::pair{true, Ramp{}},
                                      std::pair{false, Ramp{0.25, -0.1}}, std::pair{true, Ramp{0.25, -0.1}}}) {
    const ManufacturingLimits limits = limited ? tight : loose;
    const auto [free, weights] = random_patch(0.1);
    const HeightField field = detail::field_from(cells, free, ramp);
    EXPECT_TRUE(field.is_periodic());
    EXPECT_NEAR(field.ramp().x_mm, ramp.x_mm, 1e-15);
    const FacetVisibility vis(field, domain, {6});
    const detail::HeightStep step(cells, ramp, limits, vis, domain, basis, weights, target);
    const int n = step.NumParameters();
    double cost = 0.0;
    Eigen::VectorXd analytic(n), differences(n);
    ASSERT_TRUE(step.Evaluate(free.data(), &cost, analytic.data()));
    EXPECT_GT(cost, 1e-3);
    constexpr double kStep = 1e-7;  // mm; the steep specular lobes curve the objective at 1e-6 already
    for (int k = 0; k < n; ++k) {
      std::vector<double> a = free, b = free;
      a[std::size_t(k)] += kStep;
      b[std::size_t(k)] -= kStep;
      double ca = 0.0, cb = 0.0;
      step.Evaluate(a.data(), &ca, nullptr);
      step.Evaluate(b.data(), &cb, nullptr);
      differences[k] = (ca - cb) / (2.0 * kStep);
    }
    const double penalty = detail::limit_penalty(field, limits);
    std::printf(
        "height step, ramp (%.2f, %.2f) mm, penalty %.3g: cost %.6f, |gradient| %.4g, differences off by %.3g\n",
        ramp.x_mm, ramp.y_mm, penalty, cost, differences.norm(), (analytic - differences).norm());
    EXPECT_EQ(penalty > 0.0, limited);
    EXPECT_LT((analytic - differences).norm(), 1e-6 * differences.norm());
  }
}

// At the heights its BFVF was computed for, the objective is Eq. 2's squared
// relative error exactly, also where facets weight only some of the basis's
// terms (the step skips the others).
TEST(HeightStep, ObjectiveAtItsOwnHeightsIsTheSquaredErrorOfEq2) {
  const gamut::Gamut& g = test::sample_gamut();
  const std::span<const CookTorrance> basis = g.data().basis;
  const AngularDomain domain = AngularDomain::from_grid({5, 12});
  BiscalePatch patch = test::random_material(4);
  const BiscalePatch target = test::random_material(9);
  // Facet f keeps f mod (terms + 1) of its terms, from none to all.
  const Eigen::Index terms = Eigen::Index(basis.size());
  for (Eigen::Index f = 0; f < patch.weights.rows(); ++f)
    for (Eigen::Index m = f % (terms + 1); m < terms; ++m) patch.weights(f, m) = 0.0;
  ASSERT_GT((patch.weights.array() == 0.0).count(), patch.weights.size() / 3);
  const BrdfSamples want =
      effective_brdf(target.field, FacetVisibility(target.field, domain, {6}), domain, basis, target.weights);
  const FacetVisibility vis(patch.field, domain, {6});
  const detail::HeightStep step(patch.field, {}, {}, vis, domain, basis, patch.weights, want);
  const double error =
      relative_brdf_error(want, effective_brdf(patch.field, vis, domain, basis, patch.weights), domain);
  EXPECT_GT(error, 0.05);
  EXPECT_NEAR(step.evaluate(patch.field), error * error, 1e-12 * error * error);
}

// Holding the facets away from some vertices (whole-surface mapping's
// sweeps) changes neither the objective nor its gradient at those vertices,
// for heights moved there.
TEST(HeightStep, HeldFacetsGiveTheSameObjectiveAtTheMovingVertices) {
  const gamut::Gamut& g = test::sample_gamut();
  const std::span<const CookTorrance> basis = g.data().basis;
  const AngularDomain domain = AngularDomain::from_grid({4, 10});
  const BiscalePatch patch = test::random_material(4), target = test::random_material(9);
  const HeightField& field = patch.field;
  const BrdfSamples want =
      effective_brdf(target.field, FacetVisibility(target.field, domain, {6}), domain, basis, target.weights);
  const FacetVisibility vis(field, domain, {6});
  const detail::HeightStep full(field, {}, {}, vis, domain, basis, patch.weights, want);
  detail::HeightStep held = full;
  const std::vector<std::size_t> moving{5, 11, 17, 23, 29, 35, 33, 34};  // the far column and part of the far row
  held.hold_facets(field, moving);
  std::vector<double> moved = field.heights();
  for (std::size_t k = 0; k < moving.size(); ++k) moved[moving[k]] += 0.01 * double(k % 3) - 0.01;
  const HeightField at = field.with_heights(moved);
  std::vector<double> d_full(moved.size(), 0.0), d_held(moved.size(), 0.0);
  const double cost = full.evaluate(at, d_full);
  EXPECT_NEAR(held.evaluate(at, d_held), cost, 1e-12 * cost);
  EXPECT_NEAR(held.evaluate(at), cost, 1e-12 * cost);
  for (std::size_t v : moving) EXPECT_NEAR(d_held[v], d_full[v], 1e-9 * std::abs(d_full[v]) + 1e-15) << "vertex " << v;
}

}  // namespace
}  // namespace biscale::mapping
