#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/rotated_brdf.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "biscale/mapping/shading_frame_mapping.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {
namespace {

using namespace test;

HeightField with_ramp(const HeightField& periodic_field, const Ramp& ramp) {
  const int n = periodic_field.n();
  std::vector<double> h;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) h.push_back(periodic_field.height(i, j) + (i * ramp.x_mm + j * ramp.y_mm) / n);
  return {periodic_field.geometry(), h};
}

// A tilted patch among explicit copies of itself, each raised by the ramps
// it is away, sees what the tiling up to a ramp shows for every direction
// that climbs the mean plane steeply enough to clear the copies before
// leaving them (relief under 0.1 mm, five copies a side); a direction that
// does not climb the mean plane is blocked.
TEST(Visibility, TilingUpToARampMatchesExplicitNeighbours) {
  const int n = 5, copies = 5, big = n * copies;
  const HeightField relief = random_material(3).field;
  const Ramp ramp{0.7 * std::tan(0.3), -0.7 * std::tan(0.2)};
  const HeightField h = with_ramp(relief, ramp);
  ASSERT_TRUE(h.is_periodic());
  std::vector<double> heights;
  for (int j = 0; j <= big; ++j)
    for (int i = 0; i <= big; ++i)
      heights.push_back(relief.height(i % n, j % n) + ((i - 2 * n) * ramp.x_mm + (j - 2 * n) * ramp.y_mm) / n);
  const Surroundings tiled{HeightField({big, 0.14}, heights), 2 * n, 2 * n};
  const AngularDomain domain = AngularDomain::from_grid({8, 24});
  const FacetVisibility tilted(h, domain, {8}), among(h, tiled, domain, {8});
  const Vec3 mean_normal = Vec3(-ramp.x_mm / 0.7, -ramp.y_mm / 0.7, 1.0).normalized();
  int differ = 0, compared = 0, below = 0;
  for (std::size_t d = 0; d < domain.outgoing.size(); ++d) {
    const double elevation = std::asin(std::clamp(mean_normal.dot(domain.outgoing.directions[d]), -1.0, 1.0));
    for (int f = 0; f < h.facet_count(); ++f) {
      if (elevation <= 0.0) {
        ++below;
        EXPECT_EQ(tilted.fraction_out(f, d), 0.0) << "facet " << f << ", direction " << d;
      } else if (elevation > 20 * kPi / 180) {
        ++compared;
        differ += tilted.fraction_out(f, d) != among.fraction_out(f, d);
      }
    }
  }
  std::printf(
      "tiling up to a ramp vs explicit neighbours: %d of %d visible fractions differ; %d below the mean plane\n",
      differ, compared, below);
  EXPECT_GT(below, 0);
  EXPECT_LE(differ, compared / 1000);
  // An untiled field is refused.
  std::vector<double> bent = h.heights();
  bent[std::size_t(n)] += 0.01;  // vertex (n, 0): the ramp along x no longer matches row 1
  EXPECT_THROW(RayCaster(HeightField(h.geometry(), bent), Boundary::periodic), Error);
}

TEST(ShadingFrameMapping, AFlatPatchRotatesOntoItsFramesPlane) {
  BiscalePatch flat{HeightField::flat({5, 0.14}), {}};
  flat.weights = printable(77).replicate(flat.field.facet_count(), 1);
  const Vec3 normal = Vec3(0.3, -0.2, 1.0).normalized();
  const ShadingFrame frame = ShadingFrame::from_normal_tangent(normal, Vec3(0.4, 1.0, 0.0));
  const BiscalePatch r = rotate_patch(flat, frame);
  const Ramp ramp = frame_ramp(r.field.geometry(), normal);
  EXPECT_TRUE(r.field.is_periodic());
  EXPECT_NEAR(r.field.ramp().x_mm, ramp.x_mm, 1e-12);
  EXPECT_NEAR(r.field.ramp().y_mm, ramp.y_mm, 1e-12);
  EXPECT_NEAR(r.field.max_relief() - r.field.min_relief(), 0.0, 1e-12);
  for (int f = 0; f < r.field.facet_count(); ++f) {
    EXPECT_LT((r.field.facet_normal(f) - normal).norm(), 1e-12) << "facet " << f;
    EXPECT_EQ(r.weights.row(f), flat.weights.row(f));
  }
  // The identity frame changes nothing.
  const BiscalePatch known = random_material(5);
  const BiscalePatch same = rotate_patch(known, ShadingFrame());
  for (int j = 0; j <= 5; ++j)
    for (int i = 0; i <= 5; ++i)
      EXPECT_NEAR(same.field.height(i, j) - same.field.height(0, 0),
                  known.field.height(i, j) - known.field.height(0, 0), 1e-12);
  EXPECT_EQ(same.weights, known.weights);
  EXPECT_THROW(rotate_patch(known, ShadingFrame::from_normal_tangent(Vec3(1.0, 0.0, -0.1), Vec3::UnitY())), Error);
}

// A patch already in one frame turns into another: a tilted flat patch onto
// the other frame's plane, and a turn into its own frame changes nothing.
TEST(ShadingFrameMapping, APatchInOneFrameTurnsIntoAnother) {
  BiscalePatch flat{HeightField::flat({5, 0.14}), {}};
  flat.weights = printable(31).replicate(flat.field.facet_count(), 1);
  const ShadingFrame a = ShadingFrame::from_normal_tangent(Vec3(0.2, 0.1, 1.0).normalized(), Vec3(1.0, 0.3, 0.0)),
                     b = ShadingFrame::from_normal_tangent(Vec3(-0.1, 0.25, 1.0).normalized(), Vec3(0.2, 1.0, 0.0));
  const BiscalePatch in_b = rotate_patch(rotate_patch(flat, a), b, a);
  const Ramp ramp = frame_ramp(in_b.field.geometry(), b.normal());
  EXPECT_TRUE(in_b.field.is_periodic());
  EXPECT_NEAR(in_b.field.ramp().x_mm, ramp.x_mm, 1e-12);
  EXPECT_NEAR(in_b.field.ramp().y_mm, ramp.y_mm, 1e-12);
  for (int f = 0; f < in_b.field.facet_count(); ++f)
    EXPECT_LT((in_b.field.facet_normal(f) - b.normal()).norm(), 1e-12) << "facet " << f;
  const BiscalePatch known = rotate_patch(random_material(5), a);
  const BiscalePatch same = rotate_patch(known, a, a);
  for (int j = 0; j <= 5; ++j)
    for (int i = 0; i <= 5; ++i)
      EXPECT_NEAR(same.field.height(i, j) - same.field.height(0, 0),
                  known.field.height(i, j) - known.field.height(0, 0), 1e-12);
  EXPECT_EQ(same.weights, known.weights);
}

// A quarter turn about the normal maps the grid onto itself: every vertex
// takes the height of the vertex that turns onto it, every cell is split
// along the other diagonal, and so every facet is a turned facet of the
// patch with its weights; a half turn keeps the diagonals.
TEST(ShadingFrameMapping, AQuarterTurnMovesVerticesOntoVerticesAndFacetsOntoFacets) {
  const BiscalePatch known = random_material(9);
  const int n = known.field.n();
  const BiscalePatch turned = rotate_patch(known, ShadingFrame::from_normal_tangent(Vec3::UnitZ(), Vec3::UnitY()));
  // Local (a, b) goes to world (n - b, a) about the centre.
  double offset = turned.field.height(n, 0) - known.field.height(0, 0);
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a)
      EXPECT_NEAR(turned.field.height(n - b, a) - offset, known.field.height(a, b), 1e-12) << a << ", " << b;
  for (Diagonal d : turned.field.diagonals()) EXPECT_EQ(d, Diagonal::falling);
  const Mat3 quarter = rotation_about(Vec3::UnitZ(), 0.5 * kPi);
  for (int f = 0; f < turned.field.facet_count(); ++f) {
    int matches = 0;
    for (int g = 0; g < known.field.facet_count(); ++g)
      if ((quarter * known.field.facet_normal(g) - turned.field.facet_normal(f)).norm() < 1e-9 &&
          known.weights.row(g) == turned.weights.row(f))
        ++matches;
    EXPECT_GE(matches, 1) << "facet " << f << " is no turned facet";
  }
  const BiscalePatch half = rotate_patch(known, ShadingFrame::from_normal_tangent(Vec3::UnitZ(), -Vec3::UnitX()));
  for (Diagonal d : half.field.diagonals()) EXPECT_EQ(d, Diagonal::rising);
}

// From a turned start the alternation runs again with the next seeds while
// its best error stays above frame_restart_ratio times the unrotated
// patch's, up to frame_starts in all, and keeps the best; an error it
// reaches ends the restarts.
TEST(ShadingFrameMapping, ATurnedStartRunsAgainWithTheNextSeedsWhileItsErrorIsFarAboveTheUnrotated) {
  BrdfMappingOptions o = quick_options();
  o.frame_rounds = 3;
  o.frame_starts = 3;
  const MappingDomains domains(o);
  GgxMicrofacet ggx;
  ggx.kd = Rgb(0.3, 0.15, 0.05);
  ggx.f0 = Rgb::Constant(0.6);
  ggx.alpha_x = 0.15;
  ggx.alpha_y = 0.4;
  const Brdf brdf = ggx;
  const BrdfMappingResult unrotated = map_brdf(sample_target(brdf, domains), basis(), o, domains);
  const Vec3 normal = Vec3(0.2, -0.1, 1.0).normalized();
  const ShadingFrame frame =
      ShadingFrame::from_normal_tangent(normal, rotation_about(normal, 0.6) * facet_frame(normal).tangent());
  const MappingTarget rotated = sample_target(RotatedBrdf(brdf, frame), domains);
  // Each seed's alternation alone.
  std::vector<BrdfMappingResult> single;
  std::size_t best = 0;
  for (int k = 0; k < o.frame_starts; ++k) {
    BrdfMappingOptions s = turned_start_options(o);
    s.seed = o.seed + std::uint64_t(k);
    single.push_back(refine_patch(rotate_patch(unrotated.patch, frame), rotated, basis(), s, domains));
    if (single.back().fit_error < single[best].fit_error) best = single.size() - 1;
  }
  ASSERT_NE(single[0].fit_error, single[1].fit_error) << "the seeds' walks must differ for this test to show anything";

  // An unrotated error of 0 is out of reach: every start runs, the best is
  // kept, and progress climbs through all of them.
  std::vector<int> reported;
  BrdfMappingOptions watched = o;
  watched.on_round = [&](int round, int rounds) {
    EXPECT_EQ(rounds, o.frame_starts * o.frame_rounds);
    reported.push_back(round);
  };
  const BrdfMappingResult all = map_shading_frame(unrotated.patch, 0.0, frame, rotated, basis(), watched, domains);
  EXPECT_EQ(all.starts, o.frame_starts);
  EXPECT_EQ(all.seed, o.seed + best);
  EXPECT_EQ(all.fit_error, single[best].fit_error);
  EXPECT_EQ(all.error, single[best].error);
  EXPECT_EQ(all.patch.field.heights(), single[best].patch.field.heights());
  ASSERT_FALSE(reported.empty());
  EXPECT_TRUE(std::is_sorted(reported.begin(), reported.end()) &&
              std::adjacent_find(reported.begin(), reported.end()) == reported.end());
  EXPECT_GT(reported.back(), (o.frame_starts - 1) * o.frame_rounds);

  // Reached by the first start: it alone runs.
  const BrdfMappingResult first =
      map_shading_frame(unrotated.patch, single[0].fit_error, frame, rotated, basis(), o, domains);
  EXPECT_EQ(first.starts, 1);
  EXPECT_EQ(first.seed, o.seed);
  EXPECT_EQ(first.fit_error, single[0].fit_error);

  // With a ratio of 1 and the better of the first two as the bound, the
  // restarts stop as soon as it is reached.
  BrdfMappingOptions exact = o;
  exact.frame_restart_ratio = 1.0;
  const double bound = std::min(single[0].fit_error, single[1].fit_error);
  const BrdfMappingResult two = map_shading_frame(unrotated.patch, bound, frame, rotated, basis(), exact, domains);
  EXPECT_EQ(two.starts, single[1].fit_error < single[0].fit_error ? 2 : 1);
  EXPECT_EQ(two.fit_error, bound);

  EXPECT_THROW(map_shading_frame(unrotated.patch, -0.1, frame, rotated, basis(), o, domains), Error);
}

}  // namespace
}  // namespace biscale::mapping
