#include "height_step.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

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

HeightField field_from(const PatchGeometry& g, std::span<const double> free_heights) {
  const int n = g.n_h;
  std::vector<double> h(std::size_t((n + 1) * (n + 1)));
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a) {
      const int u = (b % n) * n + (a % n);
      h[std::size_t(b * (n + 1) + a)] = u == 0 ? 0.0 : free_heights[std::size_t(u - 1)];
    }
  return {g, std::move(h)};
}

std::vector<double> free_heights_of(const HeightField& field) {
  const int n = field.n();
  std::vector<double> x;
  for (int u = 1; u < n * n; ++u) x.push_back(field.height(u % n, u / n) - field.height(0, 0));
  return x;
}

// Scales the heights about their mean just enough to meet both limits: the
// range and every facet's slope tangent scale linearly with the heights.
HeightField within_limits(const HeightField& field, const ManufacturingLimits& limits) {
  double steepest = 0.0;
  for (int f = 0; f < field.facet_count(); ++f) steepest = std::max(steepest, facet_slope_tan(field, f));
  const double range = field.max_height() - field.min_height();
  double s = 1.0;
  if (range > limits.max_height_range_mm) s = std::min(s, limits.max_height_range_mm / range);
  if (steepest > std::tan(limits.max_slope_rad)) s = std::min(s, std::tan(limits.max_slope_rad) / steepest);
  if (s >= 1.0) return field;
  const std::vector<double>& h = field.heights();
  double mean = 0.0;
  for (double v : h) mean += v / double(h.size());
  std::vector<double> out(h.size());
  for (std::size_t k = 0; k < h.size(); ++k) out[k] = mean + s * (h[k] - mean);
  return {field.geometry(), std::move(out)};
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
  const std::vector<double>& h = field.heights();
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

HeightStep::HeightStep(const PatchGeometry& geometry, const ManufacturingLimits& limits, const FacetVisibility& vis,
                       const AngularDomain& domain, std::span<const CookTorrance> basis, const Eigen::MatrixXd& weights,
                       const BrdfSamples& target)
    : geometry_(geometry),
      limits_(limits),
      vis_(vis),
      domain_(domain),
      basis_(basis),
      weights_(weights),
      target_(target),
      pair_weight_(detail::pair_weights(domain)) {
  norm2_ = (target.rowwise().squaredNorm().matrix().array() * pair_weight_.array()).sum();
}

bool HeightStep::Evaluate(const double* x, double* cost, double* gradient) const {
  const int n = geometry_.n_h;
  const HeightField field = field_from(geometry_, std::span<const double>(x, std::size_t(NumParameters())));
  const int facets = field.facet_count();
  std::vector<FacetTerms> terms(static_cast<std::size_t>(facets));
  tbb::parallel_for(0, facets, [&](int f) { terms[std::size_t(f)] = facet_terms(field, f); });
  BrdfSamples sum = BrdfSamples::Zero(target_.rows(), 3);
  std::vector<double> area(domain_.outgoing.size(), 0.0);
  for (const FacetTerms& t : terms) add(t, sum, area);
  if (gradient == nullptr) {
    *cost = loss(sum, area) + limit_penalty(field, limits_);
    return true;
  }
  BrdfSamples d_sum = BrdfSamples::Zero(sum.rows(), 3);
  std::vector<double> d_area(area.size(), 0.0), d_heights(field.heights().size(), 0.0);
  *cost = loss(sum, area, &d_sum, &d_area) + limit_penalty(field, limits_, d_heights);
  // The mixtures are evaluated again, now with their Jacobians, rather than
  // kept from the first pass: a 3 x 3 Jacobian for every visible pair of
  // every facet would be tens of megabytes per evaluation.
  std::vector<Vec3> d_normal(static_cast<std::size_t>(facets));
  tbb::parallel_for(0, facets, [&](int f) {
    const Vec3 nf = field.facet_normal(f);
    const double af = field.facet_area(f);
    Vec3 d_n = Vec3::Zero();  // dL/dn_f
    double d_a = 0.0;         // dL/dA_f
    detail::visit_facet_pairs(field, vis_, domain_, f,
                              [&](std::size_t p, std::size_t, double scale, const Vec3& wi, const Vec3& wo) {
                                const auto m = detail::projected_mixture(basis_, weights_.row(f), nf, wi, wo);
                                const Eigen::Vector3d g = d_sum.row(Eigen::Index(p)).transpose();
                                const double a_gamma = scale / (nf.dot(wi) * nf.dot(wo));
                                d_a += a_gamma / af * g.dot(m.value.matrix());
                                d_n += a_gamma * m.d_normal.transpose() * g;
                              });
    for (std::size_t o = 0; o < d_area.size(); ++o)
      if (const double co = nf.dot(domain_.outgoing.directions[o]); co > 0.0) {
        const double fo = vis_.fraction_out(f, o);
        d_a += d_area[o] * fo * co;
        d_n += d_area[o] * af * fo * domain_.outgoing.directions[o];
      }
    // n = N / |N| and A = |N| / 2.
    d_normal[std::size_t(f)] = (d_n - nf * nf.dot(d_n)) / (2.0 * af) + 0.5 * d_a * nf;
  });
  for (int f = 0; f < facets; ++f) add_facet_normal_gradient(field, f, d_normal[std::size_t(f)], d_heights);
  std::fill(gradient, gradient + NumParameters(), 0.0);
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a)
      if (const int u = (b % n) * n + (a % n); u > 0) gradient[u - 1] += d_heights[std::size_t(b * (n + 1) + a)];
  return true;
}

HeightStep::FacetTerms HeightStep::facet_terms(const HeightField& field, int f) const {
  FacetTerms t;
  t.area.assign(domain_.outgoing.size(), 0.0);
  t.pair.reserve(vis_.visible_pairs(f).size());
  t.value.reserve(vis_.visible_pairs(f).size());
  const Vec3 n = field.facet_normal(f);
  detail::visit_facet_pairs(field, vis_, domain_, f,
                            [&](std::size_t p, std::size_t, double scale, const Vec3& wi, const Vec3& wo) {
                              t.pair.push_back(std::uint32_t(p));
                              t.value.push_back(detail::basis_mixture(basis_, weights_.row(f), n, wi, wo) * scale);
                            });
  detail::add_projected_area(field, vis_, domain_, f, t.area);
  return t;
}

void HeightStep::add(const FacetTerms& t, BrdfSamples& sum, std::vector<double>& area) {
  for (std::size_t k = 0; k < t.pair.size(); ++k) sum.row(Eigen::Index(t.pair[k])) += t.value[k].transpose();
  for (std::size_t o = 0; o < area.size(); ++o) area[o] += t.area[o];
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

}  // namespace biscale::mapping::detail
