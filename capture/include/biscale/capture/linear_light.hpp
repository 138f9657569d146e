#pragma once
// The forward model of a capture under the rig's linear light source: what
// the virtual lab renders and what reconstruction fits.
//
// Radiance at a sample point p seen along wo, lit by the tube (Gardner et al.
// 2003):  L(p, wo) = integral over the tube of rho(wi(s), wo) cos(theta_i)
// L_e d sin(a(s)) / r(s)^2 ds,  with wi(s), r(s) the direction and distance
// to the tube point s and a the angle between wi and the tube axis. The
// integral is taken in the angle phi subtended along the tube (where the
// diffuse part is smooth), split at the mirror direction's closest point and
// with nodes clustered there on the scale of the BRDF's roughness, so sharp
// highlights are resolved.
#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <utility>
#include <vector>

#include "biscale/capture/rig.hpp"
#include "biscale/core/geometry.hpp"

namespace biscale::capture {
namespace detail {

// Gauss-Legendre nodes and weights on [0, 1].
const std::vector<std::pair<double, double>>& gauss_legendre(int n);

}  // namespace detail

/// One quadrature node of the integral: the radiance is
/// L = L_e * sum over nodes of rho(wi, wo) * weight, the weight holding
/// cos(theta_i), the element's solid angle and the quadrature weight.
struct LightNode {
  Vec3 wi;
  double weight;
};

/// Fills `out` (room for 2 * nodes_per_side) with the nodes for point p seen
/// along wo and the tube centred at `centre`; returns how many it wrote.
inline int linear_light_nodes(double min_alpha, const Vec3& p, const Vec3& wo, const LinearLight& light,
                              const Vec3& centre, int nodes_per_side, std::span<LightNode> out) {
  const Vec3& d = light.axis;
  const Vec3 w0 = centre - p;
  // Foot of the perpendicular from p to the tube's line, and the distance.
  const double s_foot = -w0.dot(d);
  const Vec3 perp = w0 + s_foot * d;
  const double rho = perp.norm();
  const double half = 0.5 * light.length_mm;
  auto angle_of = [&](double s) { return std::atan((s - s_foot) / rho); };
  const double phi_a = angle_of(-half), phi_b = angle_of(half);

  // The highlight: the tube point closest to the mirror ray of wo.
  const Vec3 m(-wo.x(), -wo.y(), wo.z());
  const double b = d.dot(m), denom = 1.0 - b * b;
  double s_peak = denom > 1e-12 ? (b * m.dot(w0) - d.dot(w0)) / denom : s_foot;
  s_peak = std::clamp(s_peak, -half, half);
  const double phi_peak = angle_of(s_peak);
  // Lobe half-width in phi: the incident direction moves about twice as fast
  // as the half vector.
  const double width = std::max(2.0 * min_alpha, 1e-3);

  const auto& gl = detail::gauss_legendre(nodes_per_side);
  int n = 0;
  for (int side = 0; side < 2; ++side) {
    const double span = side ? phi_b - phi_peak : phi_peak - phi_a;
    if (span <= 0.0) continue;
    // offset(u) = span w u / (span (1 - u) + w u): slope w at the peak, half
    // the nodes within about w of it, reaching the tube's end at u = 1.
    for (const auto& [u, wgt] : gl) {
      const double den = span * (1.0 - u) + width * u;
      const double offset = span * width * u / den;
      const double doffset_du = span * span * width / (den * den);
      const double phi = side ? phi_peak + offset : phi_peak - offset;
      // Back to the tube: s - s_foot = rho tan(phi), ds = rho sec^2(phi) dphi.
      const double tan_phi = std::tan(phi);
      const double s = s_foot + rho * tan_phi;
      const Vec3 v = w0 + s * d;
      const double r2 = v.squaredNorm(), r = std::sqrt(r2);
      const Vec3 wi = v / r;
      const double cos_i = wi.z();
      if (cos_i <= 0.0) continue;
      // sin of the angle to the axis is rho / r; the element's solid angle
      // d ds sin(a) / r^2 with ds = rho (1 + tan^2 phi) dphi.
      out[std::size_t(n++)] = {
          wi, cos_i * light.diameter_mm * (rho / r) / r2 * rho * (1.0 + tan_phi * tan_phi) * doffset_du * wgt};
    }
  }
  return n;
}

/// The integral above for one point, light position and BRDF (any type with
/// eval(wi, wo)).
template <typename B>
Rgb linear_light_radiance(const B& brdf, double min_alpha, const Vec3& p, const Vec3& wo, const LinearLight& light,
                          const Vec3& centre, int nodes_per_side) {
  std::array<LightNode, 128> nodes;
  const int n = linear_light_nodes(min_alpha, p, wo, light, centre, nodes_per_side, nodes);
  Rgb sum = Rgb::Zero();
  for (int k = 0; k < n; ++k) sum += brdf.eval(nodes[std::size_t(k)].wi, wo) * nodes[std::size_t(k)].weight;
  return sum * light.radiance;
}

}  // namespace biscale::capture
