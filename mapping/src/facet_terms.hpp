#pragma once
// The one loop over Eq. 2's terms: every pair a facet sees, with the facet's
// normal, area and cosines taken from `field` and its visibility fractions
// from `vis`. When `field` is the height field `vis` was computed for, this is
// Eq. 2 exactly; when the heights have moved, it is the effective BRDF with
// the BFVF held fixed, the model the height step of BRDF mapping optimizes.
#include <span>
#include <utility>
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf_models.hpp"
#include "biscale/mapping/height_field.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping::detail {

/// The metric's quadrature weight of every pair p = o Ni + i.
inline Eigen::VectorXd pair_weights(const AngularDomain& domain) {
  Eigen::VectorXd w(Eigen::Index(domain.pair_count()));
  const std::size_t ni = domain.incident.size();
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i) w[Eigen::Index(o * ni + i)] = domain.pair_weight(i, o);
  return w;
}

/// Calls visit(p, o, scale, wi, wo) for every pair p = o Ni + i facet f sees
/// with both cosines positive, scale = A(f) (gamma_f / A(f)) (n_f . wi)
/// (n_f . wo), directions in the patch frame: multiplied by the facet's BRDF
/// (turned to n_f) and divided by A(wo), it is the facet's term of Eq. 2.
/// `pairs`: a contiguous part of facet f's visible pairs, the overload
/// below all of them.
template <typename Visit>
void visit_facet_pairs(const HeightField& field, const AngularDomain& domain, int f, std::span<const VisiblePair> pairs,
                       Visit&& visit) {
  const Vec3 n = field.facet_normal(f);
  const double area = field.facet_area(f);
  const std::size_t ni = domain.incident.size();
  for (const VisiblePair& vp : pairs) {
    const std::size_t o = vp.pair / ni, i = vp.pair % ni;
    const Vec3& wi = domain.incident.directions[i];
    const Vec3& wo = domain.outgoing.directions[o];
    const double ci = n.dot(wi), co = n.dot(wo);
    if (ci <= 0.0 || co <= 0.0) continue;
    visit(std::size_t(vp.pair), o, area * vp.fraction * ci * co, wi, wo);
  }
}

template <typename Visit>
void visit_facet_pairs(const HeightField& field, const FacetVisibility& vis, const AngularDomain& domain, int f,
                       Visit&& visit) {
  visit_facet_pairs(field, domain, f, vis.visible_pairs(f), std::forward<Visit>(visit));
}

/// The specular factor sigma_m of every basis term at one pair seen by a
/// facet of normal n (each term is kd_m / pi + ks_m sigma_m), into `sigma`.
inline void specular_factors(std::span<const CookTorrance> basis, const Vec3& n, const Vec3& wi, const Vec3& wo,
                             std::span<double> sigma) {
  const auto pair = CookTorrance::PairGeometry::about(n, wi, wo);
  for (std::size_t m = 0; m < basis.size(); ++m) sigma[m] = CookTorrance::specular(basis[m].alpha, basis[m].f0, pair);
}

/// Eq. 6: the facet BRDF sum_m w_m rho_m on a facet of normal n, directions
/// in the patch frame, the pair's geometry computed once for all terms.
template <typename Weights>
Rgb basis_mixture(std::span<const CookTorrance> basis, const Weights& w, const Vec3& n, const Vec3& wi,
                  const Vec3& wo) {
  const auto pair = CookTorrance::PairGeometry::about(n, wi, wo);
  Rgb v = Rgb::Zero();
  for (std::size_t m = 0; m < basis.size(); ++m)
    if (w[Eigen::Index(m)] != 0.0) v += w[Eigen::Index(m)] * basis[m].eval(pair);
  return v;
}

/// (n . wi)(n . wo) times Eq. 6's mixture: the part of a facet's term of
/// Eq. 2 that moves with its normal n (the BFVF held fixed), and its
/// Jacobian in n (row c: channel c), for the height step's gradient.
struct ProjectedMixture {
  Rgb value = Rgb::Zero();
  Eigen::Matrix3d d_normal = Eigen::Matrix3d::Zero();
};

template <typename Weights>
ProjectedMixture projected_mixture(std::span<const CookTorrance> basis, const Weights& w, const Vec3& n, const Vec3& wi,
                                   const Vec3& wo) {
  ProjectedMixture out;
  const auto pair = CookTorrance::PairGeometry::about(n, wi, wo);
  if (!pair.lit) return out;
  const double ci = n.dot(wi), co = n.dot(wo);
  const Vec3 h = (wi + wo).normalized();
  const double nh = n.dot(h);
  // The V-groove G's active branch, as a gradient of log G in n.
  const double g_o = 2.0 * nh * co / pair.oh, g_i = 2.0 * nh * ci / pair.oh;
  Vec3 d_log_g = Vec3::Zero();
  if (g_o < 1.0 && g_o <= g_i)
    d_log_g = h / nh + wo / co;
  else if (g_i < 1.0)
    d_log_g = h / nh + wi / ci;
  const Vec3 d_cc = co * wi + ci * wo;
  for (std::size_t m = 0; m < basis.size(); ++m) {
    const double wm = w[Eigen::Index(m)];
    if (wm == 0.0) continue;
    const CookTorrance& b = basis[m];
    const Rgb diffuse = wm * kInvPi * b.kd;
    // ci co D F G / (4 ci co), with d log D / d(n.h) = 2 / (alpha^2 (n.h)^3) - 4 / (n.h) (Beckmann).
    const double q = ci * co * CookTorrance::specular(b.alpha, b.f0, pair);
    const Vec3 d_q = q * ((2.0 / (b.alpha * b.alpha * nh * nh * nh) - 4.0 / nh) * h + d_log_g);
    out.value += diffuse * (ci * co) + wm * q * b.ks;
    out.d_normal += diffuse.matrix() * d_cc.transpose() + (wm * b.ks).matrix() * d_q.transpose();
  }
  return out;
}

/// Facet f's share of Eq. 3's A(wo) for every outgoing direction, added to `area`.
inline void add_projected_area(const HeightField& field, const FacetVisibility& vis, const AngularDomain& domain, int f,
                               std::span<double> area) {
  const Vec3 n = field.facet_normal(f);
  const double a = field.facet_area(f);
  for (std::size_t o = 0; o < area.size(); ++o)
    if (const double co = n.dot(domain.outgoing.directions[o]); co > 0.0) area[o] += a * vis.fraction_out(f, o) * co;
}

}  // namespace biscale::mapping::detail
