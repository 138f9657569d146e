#include <gtest/gtest.h>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {
namespace {

using test::directions;
using test::random_periodic;

// A patch among explicit copies of itself sees what the periodic tiling
// shows, as long as no ray can rise past the copies before clearing the
// surface: heights under 0.05 mm reach at most 0.05 tan(82.5 deg) = 0.38 mm,
// two copies (1.4 mm) are around the centre one.
TEST(Visibility, ExplicitNeighboursMatchThePeriodicTiling) {
  const int n = 5, copies = 5, big = n * copies;
  const HeightField h = random_periodic(n, 0.14, 0.05, 21);
  std::vector<double> heights;
  for (int j = 0; j <= big; ++j)
    for (int i = 0; i <= big; ++i) heights.push_back(h.height(i % n, j % n));
  const Surroundings tiled{HeightField({big, 0.14}, heights), 2 * n, 2 * n};
  const AngularDomain domain = AngularDomain::from_grid({6, 24});
  const FacetVisibility periodic(h, domain, {8}), among(h, tiled, domain, {8});
  int differ = 0, total = 0;
  for (int f = 0; f < h.facet_count(); ++f)
    for (std::size_t d = 0; d < domain.outgoing.size(); ++d, ++total)
      differ += periodic.fraction_out(f, d) != among.fraction_out(f, d);
  std::printf("explicit neighbours vs periodic tiling: %d of %d visible fractions differ\n", differ, total);
  EXPECT_LE(differ, total / 1000);
  const std::vector<CookTorrance> basis = {{Rgb(0.2, 0.1, 0.1), Rgb(0.5, 0.5, 0.5), 0.2, 0.9}};
  const Eigen::MatrixXd w = Eigen::MatrixXd::Ones(h.facet_count(), 1);
  EXPECT_LT(relative_brdf_error(effective_brdf(h, periodic, domain, basis, w),
                                effective_brdf(h, among, domain, basis, w), domain),
            1e-3);
}

// A flat patch at the bottom of a pit: walls 1 mm high one cell beyond its
// edges shadow grazing light that the periodic flat plane lets through.
TEST(Visibility, ExplicitNeighboursCastShadows) {
  const int n = 5, big = 3 * n;
  const HeightField flat = HeightField::flat({n, 0.14});
  std::vector<double> heights;
  for (int j = 0; j <= big; ++j)
    for (int i = 0; i <= big; ++i) heights.push_back(i >= n && i <= 2 * n && j >= n && j <= 2 * n ? 0.0 : 1.0);
  const Surroundings pit{HeightField({big, 0.14}, heights), n, n};
  AngularDomain domain;
  domain.incident = directions({{0, 0}, {80, 0}, {80, 135}});
  domain.outgoing = directions({{0, 0}});
  const FacetVisibility open(flat, domain, {8}), walled(flat, pit, domain, {8});
  for (int f = 0; f < flat.facet_count(); ++f) {
    EXPECT_EQ(walled.fraction_in(f, 0), 1.0);  // straight up
    EXPECT_EQ(open.fraction_in(f, 1), 1.0);
    EXPECT_EQ(walled.fraction_in(f, 1), 0.0);  // 10 degrees above the horizon, towards a wall
    EXPECT_EQ(walled.fraction_in(f, 2), 0.0);
  }
  // The patch must sit in its surroundings with the same heights.
  EXPECT_THROW(FacetVisibility(flat, Surroundings{HeightField({big, 0.14}, heights), 0, 0}, domain), Error);
  EXPECT_THROW(FacetVisibility(flat, Surroundings{HeightField({big, 0.14}, heights), 2 * n + 1, n}, domain), Error);
  EXPECT_THROW(FacetVisibility(flat, Surroundings{HeightField({big, 0.2}, heights), n, n}, domain), Error);
}

}  // namespace
}  // namespace biscale::mapping
