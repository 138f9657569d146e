#include "height_step.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "biscale/core/check.hpp"
#include "biscale/core/error.hpp"
#include "facet_terms.hpp"

namespace biscale::mapping::detail {
namespace {

double facet_slope_tan(const HeightField& field, int f) {
  const Vec3 n = field.facet_normal(f);
  return std::hypot(n.x(), n.y()) / n.z();
}

// Adds dL/dh for facet f's vertices to `d_heights` (indexed as
// HeightField::heights()), given dL/dN for its unnormalized normal
// N = (p1 - p0) x (p2 - p0), which is linear in each vertex height.
void add_facet_normal_gradient(const HeightField& field, int f, const Vec3& d_normal, std::span<double> d_heights) {
  const auto p = field.facet_vertices(f);
  const auto idx = field.facet_vertex_indices(f);
  const Vec3 e1 = p[1] - p[0], e2 = p[2] - p[0];
  const double d1 = d_normal.dot(Vec3::UnitZ().cross(e2)), d2 = d_normal.dot(e1.cross(Vec3::UnitZ()));
  const double d[3] = {-d1 - d2, d1, d2};
  for (int k = 0; k < 3; ++k) {
    const auto [a, b] = idx[std::size_t(k)];
    d_heights[std::size_t(b * (field.n() + 1) + a)] += d[k];
  }
}

}  // namespace

HeightField field_from(const HeightField& cells, std::span<const double> free_heights, const Ramp& ramp) {
  const int n = cells.n();
  std::vector<double> h(std::size_t((n + 1) * (n + 1)));
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a) {
      const int u = (b % n) * n + (a % n);
      h[std::size_t(b * (n + 1) + a)] =
          (u == 0 ? 0.0 : free_heights[std::size_t(u - 1)]) + (a == n ? ramp.x_mm : 0.0) + (b == n ? ramp.y_mm : 0.0);
    }
  return cells.with_heights(std::move(h));
}

std::vector<double> free_heights_of(const HeightField& field) {
  const int n = field.n();
  std::vector<double> x;
  for (int u = 1; u < n * n; ++u) x.push_back(field.height(u % n, u / n) - field.height(0, 0));
  return x;
}

namespace {

// Every vertex's relief (HeightField::relief), as heights() orders them.
std::vector<double> reliefs(const HeightField& field) {
  std::vector<double> r;
  for (int j = 0; j <= field.n(); ++j)
    for (int i = 0; i <= field.n(); ++i) r.push_back(field.relief(i, j));
  return r;
}

}  // namespace

// Scales the relief about its mean just enough to meet both limits: the
// relief's range and (the mean plane being within the slope limit) every
// facet's slope tangent shrink as the relief is scaled down.
HeightField within_limits(const HeightField& field, const ManufacturingLimits& limits) {
  const std::vector<double> r = reliefs(field);
  const auto steepest = [&](double s) {
    double t = 0.0;
    const std::vector<double>& h = field.heights();
    std::vector<double> scaled(h.size());
    for (std::size_t k = 0; k < h.size(); ++k) scaled[k] = h[k] - (1.0 - s) * r[k];
    const HeightField f = field.with_heights(std::move(scaled));
    for (int k = 0; k < f.facet_count(); ++k) t = std::max(t, facet_slope_tan(f, k));
    return t;
  };
  const double range = *std::max_element(r.begin(), r.end()) - *std::min_element(r.begin(), r.end());
  const double max_tan = std::tan(limits.max_slope_rad);
  double s = 1.0;
  if (range > limits.max_height_range_mm) s = limits.max_height_range_mm / range;
  if (steepest(s) > max_tan) {
    // Without a ramp the slopes scale with the heights; with one, bisect on
    // the scale (the ramp alone must meet the limit).
    const Ramp ramp = field.ramp();
    if (ramp.x_mm == 0.0 && ramp.y_mm == 0.0) {
      s = std::min(s, max_tan / steepest(1.0));
    } else {
      double lo = 0.0, hi = s;
      if (steepest(0.0) > max_tan)
        throw Error("BRDF mapping: the patch's mean plane alone is steeper than the maximum facet slope");
      for (int it = 0; it < 60; ++it) (steepest(0.5 * (lo + hi)) > max_tan ? hi : lo) = 0.5 * (lo + hi);
      s = lo;
    }
  }
  if (s >= 1.0) return field;
  double mean = 0.0;
  for (double v : r) mean += v / double(r.size());
  const std::vector<double>& h = field.heights();
  std::vector<double> out(h.size());
  for (std::size_t k = 0; k < h.size(); ++k) out[k] = h[k] - r[k] + mean + s * (r[k] - mean);
  return field.with_heights(std::move(out));
}

bool cells_within_slope_limit(const HeightField& field, std::span<const std::size_t> cells,
                              const ManufacturingLimits& limits) {
  const double max_tan = std::tan(limits.max_slope_rad);
  for (const std::size_t c : cells)
    for (const int f : {int(2 * c), int(2 * c + 1)})
      if (facet_slope_tan(field, f) > max_tan) return false;
  return true;
}

double limit_penalty(const HeightField& field, const ManufacturingLimits& limits, std::span<double> d_heights) {
  constexpr double kStiffness = 10.0;
  double p = 0.0;
  const double t = std::tan(limits.max_slope_rad);
  for (int f = 0; f < field.facet_count(); ++f) {
    const auto v = field.facet_vertices(f);
    const Vec3 n = (v[1] - v[0]).cross(v[2] - v[0]);
    const double lateral = std::hypot(n.x(), n.y()), excess = lateral / n.z() - t;
    if (excess <= 0.0) continue;
    p += kStiffness * excess * excess;
    if (!d_heights.empty())
      add_facet_normal_gradient(
          field, f, 2.0 * kStiffness * excess * Vec3(n.x() / lateral, n.y() / lateral, -lateral / n.z()) / n.z(),
          d_heights);
  }
  const std::vector<double> h = reliefs(field);
  const double r = limits.max_height_range_mm;
  for (std::size_t a = 0; a < h.size(); ++a)
    for (std::size_t b = a + 1; b < h.size(); ++b)
      if (const double excess = (std::abs(h[a] - h[b]) - r) / r; excess > 0.0) {
        p += kStiffness * excess * excess;
        if (d_heights.empty()) continue;
        const double d = 2.0 * kStiffness * excess / r * (h[a] > h[b] ? 1.0 : -1.0);
        d_heights[a] += d;
        d_heights[b] -= d;
      }
  return p;
}

HeightStep::HeightStep(const HeightField& cells, const Ramp& ramp, const ManufacturingLimits& limits,
                       const FacetVisibility& vis, const AngularDomain& domain, std::span<const CookTorrance> basis,
                       const Eigen::MatrixXd& weights, const BrdfSamples& target)
    : cells_(cells),
      ramp_(ramp),
      limits_(limits),
      vis_(vis),
      domain_(domain),
      target_(target),
      pair_weight_(detail::pair_weights(domain)) {
  norm2_ = (target.rowwise().squaredNorm().matrix().array() * pair_weight_.array()).sum();
  BISCALE_CHECK_EQ(weights.rows(), Eigen::Index(vis.facet_count()));
  BISCALE_CHECK_EQ(weights.cols(), Eigen::Index(basis.size()));
  mixture_.resize(std::size_t(weights.rows()));
  for (Eigen::Index f = 0; f < weights.rows(); ++f) {
    std::vector<Eigen::Index> weighted;
    for (Eigen::Index m = 0; m < weights.cols(); ++m)
      if (weights(f, m) != 0.0) weighted.push_back(m);
    FacetMixture& mix = mixture_[std::size_t(f)];
    mix.specular.resize(Eigen::Index(weighted.size()), 3);
    mix.two_over_a2.resize(Eigen::Index(weighted.size()));
    mix.diffuse.setZero();
    for (std::size_t k = 0; k < weighted.size(); ++k) {
      const double w = weights(f, weighted[k]);
      const CookTorrance& b = basis[std::size_t(weighted[k])];
      mix.lobes.push_back(b);
      mix.specular.row(Eigen::Index(k)) = w * b.ks.matrix().transpose();
      mix.two_over_a2[Eigen::Index(k)] = 2.0 / (b.alpha * b.alpha);
      mix.diffuse += w * kInvPi * b.kd.matrix();
    }
  }
  inv_sum_length_.resize(domain.pair_count());
  const std::size_t ni = domain.incident.size();
  for (std::size_t p = 0; p < inv_sum_length_.size(); ++p)
    inv_sum_length_[p] = 1.0 / (domain.incident.directions[p % ni] + domain.outgoing.directions[p / ni]).norm();
}

bool HeightStep::Evaluate(const double* x, double* cost, double* gradient) const {
  const int n = cells_.n();
  const HeightField field = field_from(cells_, std::span<const double>(x, std::size_t(NumParameters())), ramp_);
  if (gradient == nullptr) {
    *cost = evaluate(field);
    return true;
  }
  std::vector<double> d_heights(field.heights().size(), 0.0);
  *cost = evaluate(field, d_heights);
  std::fill(gradient, gradient + NumParameters(), 0.0);
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a)
      if (const int u = (b % n) * n + (a % n); u > 0) gradient[u - 1] += d_heights[std::size_t(b * (n + 1) + a)];
  return true;
}

void HeightStep::hold_facets(const HeightField& field, std::span<const std::size_t> moving) {
  const int facets = field.facet_count();
  held_.assign(std::size_t(facets), 1);
  for (int f = 0; f < facets; ++f)
    for (const auto& [a, b] : field.facet_vertex_indices(f))
      if (std::find(moving.begin(), moving.end(), std::size_t(b * (field.n() + 1) + a)) != moving.end())
        held_[std::size_t(f)] = 0;
  held_sum_ = BrdfSamples::Zero(target_.rows(), 3);
  held_area_.assign(domain_.outgoing.size(), 0.0);
  for (int f = 0; f < facets; ++f) {
    if (!held_[std::size_t(f)]) continue;
    const FacetLobes t = facet_lobes(field, f);
    const double af = field.facet_area(f);
    for (std::size_t k = 0; k < t.pair.size(); ++k)
      held_sum_.row(Eigen::Index(t.pair[k])) += af * t.fraction[k] * t.value.row(Eigen::Index(k));
    for (std::size_t o = 0; o < held_area_.size(); ++o) held_area_[o] += t.area[o];
  }
}

double HeightStep::evaluate(const HeightField& field, std::span<double> d_heights) const {
  const int facets = field.facet_count();
  const auto held = [&](int f) { return !held_.empty() && held_[std::size_t(f)]; };
  std::vector<FacetLobes> lobes(static_cast<std::size_t>(facets));
  tbb::parallel_for(0, facets, [&](int f) {
    if (!held(f)) lobes[std::size_t(f)] = facet_lobes(field, f);
  });
  BrdfSamples sum = held_.empty() ? BrdfSamples::Zero(target_.rows(), 3) : held_sum_;
  std::vector<double> area = held_.empty() ? std::vector<double>(domain_.outgoing.size(), 0.0) : held_area_;
  for (int f = 0; f < facets; ++f) {
    if (held(f)) continue;
    const FacetLobes& t = lobes[std::size_t(f)];
    const double af = field.facet_area(f);
    for (std::size_t k = 0; k < t.pair.size(); ++k)
      sum.row(Eigen::Index(t.pair[k])) += af * t.fraction[k] * t.value.row(Eigen::Index(k));
    for (std::size_t o = 0; o < area.size(); ++o) area[o] += t.area[o];
  }
  if (d_heights.empty()) return loss(sum, area) + limit_penalty(field, limits_);
  BrdfSamples d_sum = BrdfSamples::Zero(sum.rows(), 3);
  std::vector<double> d_area(area.size(), 0.0);
  const double cost = loss(sum, area, &d_sum, &d_area) + limit_penalty(field, limits_, d_heights);
  std::vector<Vec3> d_normal(static_cast<std::size_t>(facets));
  tbb::parallel_for(0, facets, [&](int f) {
    if (held(f)) return;
    const FacetLobes& t = lobes[std::size_t(f)];
    const Vec3 nf = field.facet_normal(f);
    const double af = field.facet_area(f);
    const Eigen::Index count = Eigen::Index(t.pair.size());
    Eigen::MatrixX3d g(count, 3);  // dL/dS_p of each pair
    for (Eigen::Index k = 0; k < count; ++k) g.row(k) = d_sum.row(Eigen::Index(t.pair[std::size_t(k)])).matrix();
    // The mixture's Jacobian in n applied to g. With q_m = (n.wi)(n.wo) sigma_m,
    // d q_m / dn = q_m ((2 / (alpha_m^2 (n.h)^3) - 4 / (n.h)) h + d log G / dn)
    // (Beckmann's D; the V-groove G's active branch), so J' g needs only the
    // sums over terms of b_m q_m (q0) and b_m q_m 2 / alpha_m^2 (qa),
    // b_m = w_m ks_m . g.
    const FacetMixture& mix = mixture_[std::size_t(f)];
    Eigen::ArrayXd q0 = Eigen::ArrayXd::Zero(count), qa = Eigen::ArrayXd::Zero(count);
    for (Eigen::Index m = 0; m < mix.specular.rows(); ++m) {
      const Eigen::ArrayXd bq = (g * mix.specular.row(m).transpose()).array() * t.q.col(m);
      q0 += bq;
      qa += mix.two_over_a2[m] * bq;
    }
    const Eigen::ArrayXd gd = (g * mix.diffuse).array();
    const Eigen::ArrayXd g_value = (g.array() * t.value).rowwise().sum();
    // With h = s (wi + wo), s = 1 / |wi + wo|: n.h = (ci + co) s, wo.h = 1 / (2 s),
    // and each pair's share of J' g lies along its wi and wo.
    Vec3 d_n = Vec3::Zero();  // dL/dn_f
    double d_a = 0.0;         // dL/dA_f
    PairSplitter split(domain_.incident.size());
    for (Eigen::Index k = 0; k < count; ++k) {
      const std::uint32_t p = t.pair[std::size_t(k)];
      const auto [i, o] = split(p);
      const double s = inv_sum_length_[p], ci = t.ci[std::size_t(k)], co = t.co[std::size_t(k)];
      const double nh = (ci + co) * s;
      double along_i = gd[k] * co, along_o = gd[k] * ci, along_h = qa[k] / (nh * nh * nh) - 4.0 * q0[k] / nh;
      // G = min(1, g_o, g_i) with g_o = 2 (n.h) co / (wo.h) = 4 (n.h) s co, g_i likewise.
      if (4.0 * nh * s * std::min(ci, co) < 1.0) {
        along_h += q0[k] / nh;
        if (co <= ci)
          along_o += q0[k] / co;
        else
          along_i += q0[k] / ci;
      }
      const double fraction = t.fraction[std::size_t(k)];
      d_a += fraction * g_value[k];
      d_n += af * fraction *
             ((along_i + along_h * s) * domain_.incident.directions[i] +
              (along_o + along_h * s) * domain_.outgoing.directions[o]);
    }
    for (std::size_t o = 0; o < d_area.size(); ++o)
      if (const double co = nf.dot(domain_.outgoing.directions[o]); co > 0.0) {
        const double fo = vis_.fraction_out(f, o);
        d_a += d_area[o] * fo * co;
        d_n += d_area[o] * af * fo * domain_.outgoing.directions[o];
      }
    // n = N / |N| and A = |N| / 2.
    d_normal[std::size_t(f)] = (d_n - nf * nf.dot(d_n)) / (2.0 * af) + 0.5 * d_a * nf;
  });
  for (int f = 0; f < facets; ++f)
    if (!held(f)) add_facet_normal_gradient(field, f, d_normal[std::size_t(f)], d_heights);
  return cost;
}

HeightStep::FacetLobes HeightStep::facet_lobes(const HeightField& field, int f) const {
  FacetLobes t;
  PairGeometryBlock pairs;
  const std::size_t visible = vis_.visible_pairs(f).size();
  pairs.reserve(visible);
  t.pair.reserve(visible);
  for (auto* v : {&t.fraction, &t.ci, &t.co}) v->reserve(visible);
  detail::visit_facet_pairs(field, vis_, domain_, f, [&](const detail::FacetPair& p) {
    t.pair.push_back(std::uint32_t(p.pair));
    t.fraction.push_back(p.fraction);
    t.ci.push_back(p.ci);
    t.co.push_back(p.co);
    pairs.add(p, p.ci * p.co);
  });
  const Eigen::Index count = Eigen::Index(t.pair.size());
  Eigen::ArrayXd cc(count);
  for (Eigen::Index k = 0; k < count; ++k) cc[k] = pairs.weight(std::size_t(k));
  const FacetMixture& mix = mixture_[std::size_t(f)];
  t.q = pairs.specular_factors(mix.lobes).colwise() * cc;
  // Term by term: a facet weights few terms, too few for a matrix product.
  t.value.resize(count, 3);
  for (Eigen::Index c = 0; c < 3; ++c) {
    t.value.col(c) = mix.diffuse[c] * cc;
    for (Eigen::Index m = 0; m < mix.specular.rows(); ++m) t.value.col(c) += mix.specular(m, c) * t.q.col(m);
  }
  t.area.assign(domain_.outgoing.size(), 0.0);
  detail::add_projected_area(field, vis_, domain_, f, t.area);
  return t;
}

// The error of the sums S_p and areas A(wo); with `d_sum` and `d_area`
// (zeros, sized as those), dL/dS_p and dL/dA(wo) are added there.
double HeightStep::loss(const BrdfSamples& sum, const std::vector<double>& area, BrdfSamples* d_sum,
                        std::vector<double>* d_area) const {
  const std::size_t ni = domain_.incident.size();
  double e = 0.0;
  for (Eigen::Index p = 0; p < sum.rows(); ++p) {
    const std::size_t o = std::size_t(p) / ni;
    const double a = area[o];
    const Eigen::Array3d fit = a > 0.0 ? Eigen::Array3d(sum.row(p).transpose() / a) : Eigen::Array3d::Zero();
    const Eigen::Array3d r = fit - target_.row(p).transpose();
    e += pair_weight_[p] * r.matrix().squaredNorm();
    if (!d_sum) continue;
    const Eigen::Array3d g =
        a > 0.0 ? Eigen::Array3d(2.0 * pair_weight_[p] * r / (a * norm2_)) : Eigen::Array3d::Zero();
    (*d_area)[o] -= (g * fit).sum();
    d_sum->row(p) += g.transpose();
  }
  return e / norm2_;
}

StepDirections draw_step_directions(const ThetaPhiGrid& grid, const AngularDomain& error, int per_row,
                                    std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto draw = [&](const DirectionSet& all, DirectionSet& set) {
    std::vector<std::size_t> picked;
    for (int it = 0; it < grid.n_theta; ++it)
      for (int k = 0; k < per_row; ++k) {
        const int ip = std::min(grid.n_phi - 1, int((k + u(rng)) * grid.n_phi / per_row));
        picked.push_back(std::size_t(grid.index(it, ip)));
        set.directions.push_back(all.directions[picked.back()]);
        set.weights.push_back(all.weights[picked.back()]);
      }
    return picked;
  };
  StepDirections d;
  d.incident = draw(error.incident, d.domain.incident);
  d.outgoing = draw(error.outgoing, d.domain.outgoing);
  return d;
}

StepDomain draw_step_domain(const ThetaPhiGrid& grid, const AngularDomain& error, const BrdfSamples& target,
                            int per_row, std::mt19937_64& rng) {
  StepDirections d = draw_step_directions(grid, error, per_row, rng);
  StepDomain s{std::move(d.domain), BrdfSamples(Eigen::Index(d.incident.size() * d.outgoing.size()), 3)};
  for (std::size_t o = 0; o < d.outgoing.size(); ++o)
    for (std::size_t i = 0; i < d.incident.size(); ++i)
      s.target.row(Eigen::Index(o * d.incident.size() + i)) =
          target.row(Eigen::Index(d.outgoing[o] * error.incident.size() + d.incident[i]));
  return s;
}

ceres::GradientProblemSolver::Options lbfgs_options(int iterations) {
  ceres::GradientProblemSolver::Options options;
  options.line_search_direction_type = ceres::LBFGS;
  options.max_num_iterations = iterations;
  options.logging_type = ceres::SILENT;
  return options;
}

void minimize_heights(ceres::FirstOrderFunction* objective, std::vector<double>& x, int iterations) {
  ceres::GradientProblem problem(objective);
  ceres::GradientProblemSolver::Options options = lbfgs_options(iterations);
  options.function_tolerance = 1e-7;
  options.gradient_tolerance = 1e-12;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(options, problem, x.data(), &summary);
}

}  // namespace biscale::mapping::detail
