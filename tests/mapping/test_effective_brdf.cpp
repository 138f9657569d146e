#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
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

TEST(EffectiveBrdf, FlatPatchIsTheBrdfTimesTheCosine) {
  const HeightField flat = HeightField::flat({});
  const AngularDomain domain = AngularDomain::from_grid({6, 24});
  const FacetVisibility vis(flat, domain);
  const Brdf ct(CookTorrance{Rgb(0.1, 0.2, 0.3), Rgb(0.8, 0.7, 0.6), 0.15, 0.9});
  const std::vector<Brdf> facets(std::size_t(flat.facet_count()), ct);
  const BrdfSamples got = effective_brdf(flat, vis, domain, facets), want = sample_brdf(ct, domain);
  EXPECT_LT((got - want).abs().maxCoeff(), 1e-12 * want.abs().maxCoeff());
  EXPECT_EQ(flat.facet_count(), 50);
  EXPECT_NEAR(flat.size_mm(), 0.7, 1e-15);
}

TEST(EffectiveBrdf, ProjectedAreaOfAPeriodicPatchIsItsFootprintTimesCosine) {
  const HeightField h = random_periodic(5, 0.14, 0.12, 7);
  const AngularDomain domain = AngularDomain::from_grid({8, 16});
  const FacetVisibility vis(h, domain);
  double worst = 0.0;
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o) {
    const double want = 0.7 * 0.7 * domain.outgoing.directions[o].z();
    worst = std::max(worst, std::abs(vis.projected_area(o) / want - 1.0));
  }
  std::printf("projected area: worst relative difference from footprint x cos %.3f%%\n", 100 * worst);
  EXPECT_LT(worst, 0.005);
}

// Grooves along y with slopes +-tan(beta): seen from a direction in the xz
// plane at theta towards the facet's side, a fraction
// min(1, 2 / (1 + tan(beta) tan(theta))) of the facet that faces it is
// visible (the V-groove masking of Torrance-Sparrow / Cook-Torrance); the
// other facet is fully visible while it faces the view (theta < pi/2 - beta)
// and hidden after.
TEST(EffectiveBrdf, VGrooveMatchesItsAnalyticMasking) {
  const double pitch = 0.14, depth = 0.1, beta = std::atan(depth / pitch);
  std::vector<double> h;
  for (int j = 0; j <= 2; ++j)
    for (int i = 0; i <= 2; ++i) h.push_back(depth * std::abs(i - 1));
  const HeightField groove({2, pitch}, h);
  AngularDomain domain;
  domain.outgoing = directions({{10, 0}, {25, 0}, {35, 0}, {50, 0}, {65, 0}, {75, 0}});
  domain.incident = domain.outgoing;
  const FacetVisibility vis(groove, domain);
  double worst = 0.0;
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o) {
    const double theta = std::acos(domain.outgoing.directions[o].z());
    const double facing = std::min(1.0, 2.0 / (1.0 + std::tan(beta) * std::tan(theta)));
    const double away = theta < kPi / 2 - beta ? 1.0 : 0.0;
    // A groove facet is a whole cell: its two triangles (equal areas) together.
    for (int f = 0; f < groove.facet_count(); f += 2) {
      const double want = groove.facet_normal(f).x() > 0 ? facing : away;
      worst = std::max(worst, std::abs(0.5 * (vis.fraction_out(f, o) + vis.fraction_out(f + 1, o)) - want));
    }
  }
  std::printf("V-groove: worst visible-fraction difference from the analytic masking %.4f\n", worst);
  EXPECT_LT(worst, 0.005);
}

// Eq. 6: the design matrix times the stacked facet weights is the effective
// BRDF of facets carrying those weighted basis BRDFs (here each facet one
// term with weight s_f, i.e. Cook-Torrance with kd and ks scaled by s_f).
TEST(EffectiveBrdf, IsLinearInTheFacetsBasisWeights) {
  const HeightField h = random_periodic(3, 0.14, 0.08, 4);
  const AngularDomain domain = AngularDomain::from_grid({4, 12});
  const FacetVisibility vis(h, domain, {8});
  const std::vector<CookTorrance> basis = {{Rgb(0.3, 0.1, 0.1), Rgb(0.2, 0.2, 0.2), 0.4, 0.9},
                                           {Rgb(0.01, 0.01, 0.01), Rgb(0.9, 0.9, 0.8), 0.1, 0.7}};
  const Eigen::MatrixXd design = effective_brdf_design(h, vis, domain, basis);
  ASSERT_EQ(design.cols(), 2 * h.facet_count());
  Eigen::VectorXd w = Eigen::VectorXd::Zero(design.cols());
  std::vector<Brdf> facets;
  for (int f = 0; f < h.facet_count(); ++f) {
    const int m = f % 2;
    const double s = 0.2 + 0.1 * (f % 5);
    w[2 * f + m] = s;
    facets.push_back(CookTorrance{s * basis[std::size_t(m)].kd, s * basis[std::size_t(m)].ks,
                                  basis[std::size_t(m)].alpha, basis[std::size_t(m)].f0});
  }
  const Eigen::VectorXd mixed = design * w;
  const BrdfSamples direct = effective_brdf(h, vis, domain, facets);
  const Eigen::Map<const Eigen::VectorXd> d(direct.data(), direct.size());
  EXPECT_LT((mixed - d).cwiseAbs().maxCoeff(), 1e-12 * d.cwiseAbs().maxCoeff());
  // The basis mixture's own path (half the pairs on this symmetric domain,
  // by reciprocity), and the same on a domain whose outgoing set differs.
  const Eigen::MatrixXd per_facet = w.reshaped(2, h.facet_count()).transpose();
  const BrdfSamples mixture = effective_brdf(h, vis, domain, basis, per_facet);
  EXPECT_LT((mixture - direct).abs().maxCoeff(), 1e-12 * direct.abs().maxCoeff());
  AngularDomain asymmetric = domain;
  asymmetric.outgoing = DirectionSet::from_grid({3, 7});
  const FacetVisibility vis_a(h, asymmetric, {8});
  const BrdfSamples a = effective_brdf(h, vis_a, asymmetric, basis, per_facet);
  const BrdfSamples b = effective_brdf(h, vis_a, asymmetric, facets);
  EXPECT_LT((a - b).abs().maxCoeff(), 1e-12 * b.abs().maxCoeff());
}

// An independent Monte Carlo ray tracer of the same tiled height field: rays
// from above along -wo over a jittered grid of the footprint, the nearest hit
// by brute force over the tiles around, a shadow ray towards wi, and the
// average of rho_f (n_f . wi) V over the hits (paper Eq. 11 sampled directly).
// A tile is searched only where the ray's stretch between the field's lowest
// and highest points passes over it: no facet lies outside that slab.
struct Tracer {
  const HeightField& h;
  int reach;  // tiles searched each side
  double z_low = *std::min_element(h.heights().begin(), h.heights().end());
  double z_high = *std::max_element(h.heights().begin(), h.heights().end());

  // Nearest hit along o + t d (t > eps): facet and t, or -1.
  std::pair<int, double> hit(const Vec3& o, const Vec3& d) const {
    // The ray's parameters inside the slab z_low <= z <= z_high (all of
    // them for a ray parallel to it), and the box its footprint spans there.
    double t0 = 0.0, t1 = 1e3;  // mm: far beyond the tiles searched
    if (std::abs(d.z()) > 1e-12) {
      const double a = (z_low - o.z()) / d.z(), b = (z_high - o.z()) / d.z();
      t0 = std::max(0.0, std::min(a, b));
      t1 = std::min(t1, std::max(a, b));
    }
    constexpr double kPad = 1e-9;  // mm: facets on a tile's edge belong to both
    const auto span = [&](double o_c, double d_c) {
      const double a = o_c + t0 * d_c, b = o_c + t1 * d_c;
      return std::pair(std::min(a, b) - kPad, std::max(a, b) + kPad);
    };
    const auto [x_lo, x_hi] = span(o.x(), d.x());
    const auto [y_lo, y_hi] = span(o.y(), d.y());
    int best = -1;
    double best_t = 1e300;
    for (int tx = -reach; tx <= reach; ++tx)
      for (int ty = -reach; ty <= reach; ++ty) {
        if ((tx + 1) * h.size_mm() < x_lo || tx * h.size_mm() > x_hi || (ty + 1) * h.size_mm() < y_lo ||
            ty * h.size_mm() > y_hi)
          continue;
        for (int f = 0; f < h.facet_count(); ++f) {
          auto v = h.facet_vertices(f);
          const Vec3 shift(tx * h.size_mm(), ty * h.size_mm(), 0.0);
          for (auto& p : v) p += shift;
          const Vec3 n = (v[1] - v[0]).cross(v[2] - v[0]);
          const double denom = n.dot(d);
          if (std::abs(denom) < 1e-300) continue;
          const double t = n.dot(v[0] - o) / denom;
          if (t <= 1e-9 || t >= best_t) continue;
          const Vec3 q = o + t * d;
          // Inside test by the signs of the edge cross products.
          bool inside = true;
          for (int e = 0; e < 3; ++e) inside = inside && (v[(e + 1) % 3] - v[e]).cross(q - v[e]).dot(n) >= 0.0;
          if (inside) {
            best = f;
            best_t = t;
          }
        }
      }
    return {best, best_t};
  }
};

TEST(EffectiveBrdf, MatchesAnIndependentMonteCarloRayTracer) {
  const HeightField h = random_periodic(3, 0.14, 0.09, 21);
  std::vector<Brdf> facets;
  for (int f = 0; f < h.facet_count(); ++f)
    facets.push_back(CookTorrance{Rgb(0.05 + 0.02 * (f % 5), 0.1, 0.2), Rgb(0.9, 0.6 + 0.05 * (f % 4), 0.5),
                                  0.15 + 0.03 * (f % 6), 0.8});
  AngularDomain domain;
  domain.incident = directions({{15, 20}, {35, 200}, {50, 90}, {55, 300}});
  domain.outgoing = directions({{0, 0}, {30, 45}, {45, 180}, {60, 250}});
  const FacetVisibility vis(h, domain, {16});
  const BrdfSamples ours = effective_brdf(h, vis, domain, facets);

  const Tracer tracer{h, 3};
  const int grid = 160;  // jittered grid^2 rays per outgoing direction
  BrdfSamples mc = BrdfSamples::Zero(ours.rows(), 3);
  const std::size_t ni = domain.incident.size();
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o) {
    const Vec3 wo = domain.outgoing.directions[o];
    std::vector<BrdfSamples> rows(std::size_t(grid), BrdfSamples::Zero(Eigen::Index(ni), 3));
    std::vector<int> hits(std::size_t(grid), 0);
    tbb::parallel_for(0, grid, [&](int gy) {
      std::mt19937_64 rng(std::uint64_t(o * 1000 + std::size_t(gy)));
      std::uniform_real_distribution<double> u(0.0, 1.0);
      for (int gx = 0; gx < grid; ++gx) {
        // Origin above the surface, on the line through the footprint point.
        const Vec3 ground((gx + u(rng)) / grid * h.size_mm(), (gy + u(rng)) / grid * h.size_mm(), 0.0);
        const Vec3 origin = ground + wo * (1.0 / wo.z());  // 1 mm up along wo
        const auto [f, t] = tracer.hit(origin, -wo);
        if (f < 0) continue;
        ++hits[std::size_t(gy)];
        const Vec3 p = origin - t * wo, n = h.facet_normal(f);
        const ShadingFrame frame = facet_frame(n);
        for (std::size_t i = 0; i < ni; ++i) {
          const Vec3 wi = domain.incident.directions[i];
          if (n.dot(wi) <= 0.0 || tracer.hit(p, wi).first >= 0) continue;
          rows[std::size_t(gy)].row(Eigen::Index(i)) +=
              facets[std::size_t(f)].eval(frame.to_local(wi), frame.to_local(wo)).transpose() * n.dot(wi);
        }
      }
    });
    int total = 0;
    BrdfSamples sum = BrdfSamples::Zero(Eigen::Index(ni), 3);
    for (int gy = 0; gy < grid; ++gy) {
      sum += rows[std::size_t(gy)];
      total += hits[std::size_t(gy)];
    }
    EXPECT_EQ(total, grid * grid);  // every ray meets a periodic surface
    mc.middleRows(Eigen::Index(o * ni), Eigen::Index(ni)) = sum / double(total);
  }
  const double e = relative_brdf_error(mc, ours, domain);  // unit weights: every pair counts alike
  double worst = 0.0;
  for (Eigen::Index p = 0; p < mc.rows(); ++p)
    worst = std::max(worst, (mc.row(p) - ours.row(p)).matrix().norm() / mc.row(p).matrix().norm());
  std::printf("effective BRDF vs Monte Carlo (%d^2 rays per view): relative error %.3f%%, worst pair %.3f%%\n", grid,
              100 * e, 100 * worst);
  EXPECT_LT(e, 0.01);
}

}  // namespace
}  // namespace biscale::mapping
