#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {
namespace {

using test::directions;
using test::random_periodic;

// A periodic field raised by `ramp` across each period, so that it tiles
// with its copies raised by as many ramps.
HeightField with_ramp(const HeightField& level, const Ramp& ramp) {
  const int n = level.n();
  std::vector<double> h;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) h.push_back(level.height(i % n, j % n) + (i * ramp.x_mm + j * ramp.y_mm) / n);
  return {level.geometry(), h};
}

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

// RayCaster walks only the cells under a ray, copy by copy when tiled. Here
// every ray is also tested against every facet that could block it: all
// facets of the 9 x 9 nearest copies of a ramped tiling (each raised by its
// ramps), or all of the open surroundings, by a plane hit and edge signs
// rather than Moller-Trumbore. Points lie on the field's facets, rays leave
// them in front and at least 12 degrees above the horizon, so none travels
// past the copies before it clears the relief.
TEST(Visibility, RaysSeeWhatATestOfEveryFacetShows) {
  const int n = 5;
  const double pitch = 0.14;
  const HeightField level = random_periodic(n, pitch, 0.15, 11), ramped = with_ramp(level, {0.05, -0.03});
  ASSERT_TRUE(ramped.is_periodic());
  std::vector<double> around;
  for (int j = 0; j <= 3 * n; ++j)
    for (int i = 0; i <= 3 * n; ++i) around.push_back(0.2 * std::abs(std::sin(1.3 * i + 0.7 * j * j)));
  const HeightField open({3 * n, pitch}, around);

  const auto blocked_by = [](const Vec3& o, const Vec3& d, const std::array<Vec3, 3>& v, double t_min) {
    const Vec3 m = (v[1] - v[0]).cross(v[2] - v[0]);
    const double along = m.dot(d);
    if (along == 0.0) return false;
    const double t = m.dot(v[0] - o) / along;
    const Vec3 q = o + t * d;
    for (int e = 0; e < 3; ++e)
      if ((v[(e + 1) % 3] - v[e]).cross(q - v[e]).dot(m) < 0.0) return false;
    return t > t_min;
  };
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int rays = 0, hidden = 0, wrong = 0;
  const auto check = [&](const HeightField& field, Boundary boundary, int copies) {
    const RayCaster caster(field, boundary);
    const Ramp ramp = boundary == Boundary::periodic ? field.ramp() : Ramp{};
    // Open, the points lie on the middle n x n cells.
    const int offset = boundary == Boundary::open ? n : 0;
    for (int r = 0; r < 4000; ++r, ++rays) {
      // A point on a facet (cell (i, j), facets 2 (j N + i) and one more), a direction in front of it.
      const int i = offset + int(u(rng) * n), j = offset + int(u(rng) * n);
      const int facet = 2 * (j * field.n() + i) + int(u(rng) * 2);
      const auto v = field.facet_vertices(facet);
      double a = u(rng), b = u(rng);
      if (a + b > 1.0) {
        a = 1.0 - a;
        b = 1.0 - b;
      }
      const Vec3 p = v[0] + a * (v[1] - v[0]) + b * (v[2] - v[0]);
      Vec3 w;
      do {
        const double z = 0.2 + 0.8 * u(rng), phi = 2 * kPi * u(rng), s = std::sqrt(1.0 - z * z);
        w = Vec3(s * std::cos(phi), s * std::sin(phi), z);
      } while (field.facet_normal(facet).dot(w) < 0.05);
      bool clear = true;
      for (int ky = -copies; ky <= copies && clear; ++ky)
        for (int kx = -copies; kx <= copies && clear; ++kx) {
          const Vec3 shift(kx * field.size_mm(), ky * field.size_mm(), kx * ramp.x_mm + ky * ramp.y_mm);
          for (int f = 0; f < field.facet_count() && clear; ++f) {
            auto t = field.facet_vertices(f);
            for (Vec3& x : t) x += shift;
            clear = !blocked_by(p, w, t, 1e-9 * field.size_mm());
          }
        }
      hidden += !clear;
      wrong += caster.visible(p, w) != clear;
    }
  };
  check(level, Boundary::periodic, 4);
  check(ramped, Boundary::periodic, 4);
  check(open, Boundary::open, 0);
  std::printf("rays against a test of every facet: %d of %d differ, %d hidden\n", wrong, rays, hidden);
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(hidden, rays / 20);  // enough of them blocked for the check to mean something
}

// FacetVisibility finds each sample point's horizon along an azimuth by a
// search over that azimuth's elevations, started from the previous point's.
// Each facet's visible fraction must be the share of its sample points (the
// centroids of its k-fold subdivision's k^2 triangles) whose own ray, cast
// one by one, is clear: on a tiling without and with a ramp and among open
// surroundings, for grid directions and scattered ones (some below the
// horizon, one at the zenith).
TEST(Visibility, EachSamplePointSeesWhatItsOwnRayShows) {
  const int n = 5;
  const double pitch = 0.14;
  const HeightField level = random_periodic(n, pitch, 0.15, 3), ramped = with_ramp(level, {0.06, -0.04});
  ASSERT_TRUE(ramped.is_periodic());
  const int big = 3 * n;
  std::vector<double> around;
  for (int j = 0; j <= big; ++j)
    for (int i = 0; i <= big; ++i) around.push_back(0.2 * std::abs(std::sin(1.7 * i + 0.9 * j * j)));
  const HeightField surroundings({big, pitch}, around);
  std::vector<double> inner;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) inner.push_back(surroundings.height(n + i, n + j));
  const HeightField middle({n, pitch}, inner);

  AngularDomain scattered;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  scattered.incident.directions.push_back(Vec3::UnitZ());
  for (int k = 0; k < 80; ++k) {
    const double z = 2.0 * u(rng) - 0.2, phi = 2 * kPi * u(rng), r = std::sqrt(std::max(0.0, 1.0 - z * z));
    scattered.incident.directions.push_back(Vec3(r * std::cos(phi), r * std::sin(phi), std::min(z, 1.0)));
  }
  scattered.incident.weights.assign(scattered.incident.size(), 1.0);
  scattered.outgoing = scattered.incident;
  const AngularDomain grid = AngularDomain::paper();

  int hidden = 0, checked = 0, wrong = 0;
  const auto check = [&](const HeightField& field, const FacetVisibility& vis, const RayCaster& caster,
                         const Vec3& offset, const DirectionSet& dirs, int k) {
    for (int f = 0; f < field.facet_count(); ++f) {
      const auto v = field.facet_vertices(f);
      const auto at = [&](double a, double b) { return v[0] + (a / k) * (v[1] - v[0]) + (b / k) * (v[2] - v[0]); };
      std::vector<Vec3> points;
      for (int a = 0; a < k; ++a)
        for (int b = 0; a + b < k; ++b) {
          points.push_back(at(a + 1.0 / 3, b + 1.0 / 3) + offset);
          if (a + b < k - 1) points.push_back(at(a + 2.0 / 3, b + 2.0 / 3) + offset);
        }
      ASSERT_EQ(int(points.size()), k * k);
      const Vec3 normal = field.facet_normal(f);
      for (std::size_t d = 0; d < dirs.size(); ++d) {
        const Vec3& w = dirs.directions[d];
        int seen = 0;
        for (const Vec3& p : points) seen += normal.dot(w) > 0.0 && caster.visible(p, w);
        hidden += normal.dot(w) > 0.0 ? k * k - seen : 0;
        checked += k * k;
        wrong += vis.fraction_in(f, d) != double(seen) / (k * k);
      }
    }
  };
  for (int k : {1, 4})
    for (const AngularDomain* domain : {&grid, static_cast<const AngularDomain*>(&scattered)}) {
      for (const HeightField* field : {&level, static_cast<const HeightField*>(&ramped)})
        check(*field, FacetVisibility(*field, *domain, {k}), RayCaster(*field, Boundary::periodic), Vec3::Zero(),
              domain->incident, k);
      check(middle, FacetVisibility(middle, Surroundings{surroundings, n, n}, *domain, {k}),
            RayCaster(surroundings, Boundary::open), Vec3(n * pitch, n * pitch, 0.0), domain->incident, k);
    }
  std::printf(
      "sample points' visibility against their own rays: %d facet fractions differ; %d of %d points hidden "
      "by the relief\n",
      wrong, hidden, checked);
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(hidden, checked / 20);  // the relief hides enough for the check to mean something
}

}  // namespace
}  // namespace biscale::mapping
