#pragma once
// The one loop over Eq. 2's terms: every pair a facet sees, with the facet's
// normal, area and cosines taken from `field` and its visibility fractions
// from `vis`. When `field` is the height field `vis` was computed for, this is
// Eq. 2 exactly; when the heights have moved, it is the effective BRDF with
// the BFVF held fixed, the model the height step of BRDF mapping optimizes.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf_models.hpp"
#include "biscale/core/vector_exp.hpp"
#include "biscale/mapping/height_field.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping::detail {

/// The metric's quadrature weight of every pair p = o Ni + i.
inline Eigen::VectorXd pair_weights(const AngularDomain& domain) {
  Eigen::VectorXd w(Eigen::Index(domain.pair_count()));
  const std::size_t ni = domain.incident.size();
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i) w[Eigen::Index(domain.pair_index(i, o))] = domain.pair_weight(i, o);
  return w;
}

/// One pair p = o Ni + i that facet f sees with both cosines positive:
/// its directions (patch frame), their cosines about n_f, the BFVF fraction
/// gamma_f / A(f), and scale = A(f) (gamma_f / A(f)) (n_f . wi) (n_f . wo):
/// multiplied by the facet's BRDF (turned to n_f) and divided by A(wo), it
/// is the facet's term of Eq. 2.
struct FacetPair {
  std::size_t pair, o;
  const Vec3& wi;
  const Vec3& wo;
  double ci, co, fraction, scale;
};

/// Splits pair numbers p = o Ni + i into (i, o). Exact for any p; it divides
/// only when o differs from the last call's, so a facet's visible pairs,
/// which come sorted, cost one division per outgoing direction.
class PairSplitter {
 public:
  explicit PairSplitter(std::size_t ni) : ni_(std::uint32_t(ni)) {}
  /// Pair numbers fit 32 bits (FacetVisibility checks).
  std::pair<std::uint32_t, std::uint32_t> operator()(std::size_t pair) {
    const std::uint32_t p = std::uint32_t(pair);
    if (p - first_ >= ni_) {  // wraps below first_
      o_ = p / ni_;
      first_ = o_ * ni_;
    }
    return {p - first_, o_};
  }

 private:
  std::uint32_t ni_, o_ = 0, first_ = 0;
};

/// Calls visit(const FacetPair&) for every pair facet f sees with both
/// cosines positive. `pairs`: a contiguous part of facet f's visible pairs,
/// the overload below all of them.
template <typename Visit>
void visit_facet_pairs(const HeightField& field, const AngularDomain& domain, int f, std::span<const VisiblePair> pairs,
                       Visit&& visit) {
  const Vec3 n = field.facet_normal(f);
  const double area = field.facet_area(f);
  PairSplitter split(domain.incident.size());
  for (const VisiblePair& vp : pairs) {
    const auto [i, o] = split(vp.pair);
    const Vec3& wi = domain.incident.directions[i];
    const Vec3& wo = domain.outgoing.directions[o];
    const double ci = n.dot(wi), co = n.dot(wo);
    if (ci <= 0.0 || co <= 0.0) continue;
    const double fraction = vp.fraction;
    visit(FacetPair{vp.pair, o, wi, wo, ci, co, fraction, area * fraction * ci * co});
  }
}

template <typename Visit>
void visit_facet_pairs(const HeightField& field, const FacetVisibility& vis, const AngularDomain& domain, int f,
                       Visit&& visit) {
  visit_facet_pairs(field, domain, f, vis.visible_pairs(f), std::forward<Visit>(visit));
}

/// The pairs that sums over a domain need: all, or on a symmetric domain the
/// pairs (i, o) with i <= o. Every basis term is reciprocal and a facet sees
/// (i, o) and (o, i) alike, so there Eq. 2's term of the mirror pair (o, i)
/// is that of (i, o) times s = A(w_o) / A(w_i) (Eq. 2 divides by the
/// outgoing projected area): an effective BRDF is computed on half the pairs,
/// and in a least squares the two rows enter the Gram as the one row scaled
/// by c = sqrt(1 + s^2), and the right-hand side with the target
/// (y_io + s y_oi) / c. Rows are numbered by outgoing direction, then
/// incident, as pairs are.
class ReciprocalRows {
 public:
  ReciprocalRows(const AngularDomain& domain, std::span<const double> area)
      : ni_(domain.incident.size()), mirrored_(domain.symmetric()), area_(area) {
    for (std::size_t o = 0; o <= domain.outgoing.size(); ++o) first_.push_back(mirrored_ ? o * (o + 1) / 2 : o * ni_);
  }
  /// The first row of outgoing direction o (o = the count: the row count).
  bool mirrored() const { return mirrored_; }
  std::size_t first(std::size_t o) const { return first_[o]; }
  bool has(std::size_t i, std::size_t o) const { return !mirrored_ || i <= o; }
  std::size_t row(std::size_t i, std::size_t o) const { return first_[o] + i; }
  /// s of pair (i, o) (0 when A(w_i) is 0: then no facet sees the mirror).
  double mirror_factor(std::size_t i, std::size_t o) const {
    return mirrored_ && i != o && area_[i] > 0.0 ? area_[o] / area_[i] : 0.0;
  }
  /// c of pair (i, o).
  double scale(std::size_t i, std::size_t o) const {
    const double s = mirror_factor(i, o);
    return std::sqrt(1.0 + s * s);
  }

 private:
  std::size_t ni_;
  bool mirrored_;
  std::span<const double> area_;
  std::vector<std::size_t> first_;
};

/// The pair geometry of many pairs on one facet, from which the specular
/// factors of every basis term come at once: CookTorrance::specular,
/// vectorized over the pairs. A pair is kept as its two cosines about the
/// facet's normal and the cosine between its directions, from which the
/// halfway vector's cosines follow without forming it.
class PairGeometryBlock {
 public:
  void clear() {
    for (auto* v : {&weight_, &ci_, &co_, &io_}) v->clear();
  }
  void reserve(std::size_t pairs) {
    for (auto* v : {&weight_, &ci_, &co_, &io_}) v->reserve(pairs);
  }
  /// A pair a facet sees, with a weight of the caller's.
  void add(const FacetPair& t, double weight) {
    weight_.push_back(weight);
    ci_.push_back(t.ci);
    co_.push_back(t.co);
    io_.push_back(t.wi.dot(t.wo));
  }
  std::size_t size() const { return weight_.size(); }
  double weight(std::size_t k) const { return weight_[k]; }

  /// sigma(k, m): term m's specular factor at pair k.
  Eigen::ArrayXXd specular_factors(std::span<const CookTorrance> basis) const {
    const Eigen::Index n = Eigen::Index(size());
    const auto map = [n](const std::vector<double>& v) { return Eigen::Map<const Eigen::ArrayXd>(v.data(), n); };
    const auto ci = map(ci_), co = map(co_);
    // With h = (wi + wo) / |wi + wo| and |wi + wo|^2 = 2 (1 + wi.wo):
    // (n.h)^2 = (ci + co)^2 / (2 (1 + wi.wo)), wo.h = |wi + wo| / 2, and the
    // V-groove's 2 (n.h) c / (wo.h) = k c with k = 2 (ci + co) / (1 + wi.wo).
    const Eigen::ArrayXd half_len2 = 1.0 + map(io_);  // |wi + wo|^2 / 2
    const Eigen::ArrayXd nh2 = (ci + co).square() / (2.0 * half_len2);
    const Eigen::ArrayXd tan2 = (1.0 - nh2) / nh2;
    const Eigen::ArrayXd k = 2.0 * (ci + co) / half_len2;
    const Eigen::ArrayXd g = (k * ci).cwiseMin(k * co).cwiseMin(1.0) / (4.0 * ci * co);
    const Eigen::ArrayXd m = (1.0 - (0.5 * half_len2).sqrt()).cwiseMax(0.0).cwiseMin(1.0);  // 1 - wo.h
    const Eigen::ArrayXd schlick = m.square().square() * m;
    const Eigen::ArrayXd lobe = g / (kPi * nh2.square());
    Eigen::ArrayXXd sigma(n, Eigen::Index(basis.size()));
    for (std::size_t t = 0; t < basis.size(); ++t) {
      const double inv_a2 = 1.0 / (basis[t].alpha * basis[t].alpha), f0 = basis[t].f0;
      auto column = sigma.col(Eigen::Index(t));
      exp_of_scaled(std::span<const double>(tan2.data(), std::size_t(n)), -inv_a2,
                    std::span<double>(column.data(), std::size_t(n)));
      column *= lobe * inv_a2 * (f0 + (1.0 - f0) * schlick);
    }
    return sigma;
  }

 private:
  std::vector<double> weight_, ci_, co_, io_;  // io: wi.wo
};

/// Facet f's share of Eq. 3's A(wo) for every outgoing direction, added to `area`.
inline void add_projected_area(const HeightField& field, const FacetVisibility& vis, const AngularDomain& domain, int f,
                               std::span<double> area) {
  const Vec3 n = field.facet_normal(f);
  const double a = field.facet_area(f);
  for (std::size_t o = 0; o < area.size(); ++o)
    if (const double co = n.dot(domain.outgoing.directions[o]); co > 0.0) area[o] += a * vis.fraction_out(f, o) * co;
}

}  // namespace biscale::mapping::detail
