#pragma once
// The virtual ink set: a hidden ground-truth isotropic BRDF for every ink
// combination, modelled on the paper's hardware (Sec. 5): a glossy silver
// metallic base coat, diffuse white ink that covers the gloss and roughens
// it, and colour inks that act as an absorbing layer on top.
//
// For coverages v_k in [0, 1] (8-bit value / 255), effective amounts
// a_k = 1 - (1 - v_k)^dot_gain; with w the white amount and sigma the summed
// absorption of the colour inks,
//   rho = T(wi) T(wo) [ (1 - w) kd / pi + w albedo_w / pi
//                       + (1 - cover w) ks F(wi.h) D_beckmann(h; alpha) G_vgroove / (4 cos_i cos_o) ],
//   alpha = alpha_base (1 + roughening w),
//   T(wi) T(wo) = exp(-sigma (p(theta_i) + p(theta_o)) / 2),  p(theta) = (1 + k) / (cos theta + k),
// k the file's path_softening (large k: an angle-independent tint).
// Each combination's lobe is the Cook-Torrance form of the measured fit it
// comes from (so single-view reflectometry can recover it), but the
// continuously varying roughness and tint, and the angle-dependent absorption,
// put the set outside any finite Cook-Torrance span: gamut fits
// of them are real approximations. Every term is reciprocal; the parameters
// of samples/inks/virtual_inks.json keep the albedo below 1.
#include <filesystem>
#include <string>
#include <vector>

#include "biscale/core/microfacet.hpp"

namespace biscale::capture {

struct VirtualInkBrdf {
  Rgb diffuse;   ///< total diffuse albedo under the colour layer
  Rgb specular;  ///< ks times the remaining gloss
  double alpha = 0.2;
  double f0 = 0.9;
  Rgb sigma;               ///< absorption of the colour layer at normal incidence
  double softening = 2.0;  ///< k of the absorption path length p(theta)

  Rgb eval(const Vec3& wi, const Vec3& wo) const {
    const double ci = wi.z(), co = wo.z();
    if (ci <= 0.0 || co <= 0.0) return Rgb::Zero();
    const Vec3 h = (wi + wo).normalized();
    const double nh = h.z(), oh = wo.dot(h);
    const double g = std::min({1.0, 2.0 * nh * co / oh, 2.0 * nh * ci / oh});  // V-groove
    const double spec = BeckmannDistribution(alpha).D(h) * schlick_fresnel(f0, oh) * g / (4.0 * ci * co);
    const double k = softening;
    const double path = 0.5 * ((1.0 + k) / (ci + k) + (1.0 + k) / (co + k));
    return (-sigma * path).exp() * (diffuse * kInvPi + specular * spec);
  }
  Rgb eval_cosine(const Vec3& wi, const Vec3& wo) const { return eval(wi, wo) * std::max(wi.z(), 0.0); }
};

class VirtualInkSet {
 public:
  /// samples/inks/virtual_inks.json (docs/formats.md, "virtual ink set").
  static VirtualInkSet read(const std::filesystem::path& path);

  const std::vector<std::string>& channels() const { return channels_; }
  /// The ground truth for 8-bit coverages, one per channel (in channels() order).
  VirtualInkBrdf brdf(const std::vector<std::uint8_t>& coverage) const;
  /// The same for continuous coverages in [0, 1].
  VirtualInkBrdf brdf_continuous(const std::vector<double>& coverage) const;

 private:
  std::vector<std::string> channels_;
  std::vector<Rgb> absorption_;  ///< per channel; zero for the white channel
  int white_ = -1;
  Rgb base_kd_, base_ks_, white_albedo_;
  double base_alpha_ = 0.2, base_f0_ = 0.9, dot_gain_ = 1.0, cover_ = 0.75, roughening_ = 2.0, softening_ = 2.0;
};

}  // namespace biscale::capture
