#pragma once
// Analytic BRDF models. Each is a small value type that evaluates linear RGB
// reflectance rho(wi, wo) [1/sr] in its local frame (+Z the normal, both
// directions pointing away from the surface); either direction below the
// horizon gives zero. The cosine factor is never included.
//
// Each model also describes its parameters (ModelInfo) so that JSON specs and
// SVBRDF parameter maps handle every model the same way.
#include <array>
#include <span>
#include <string_view>

#include "biscale/core/geometry.hpp"
#include "biscale/core/microfacet.hpp"

namespace biscale {

struct ParamInfo {
  std::string_view name;
  int channels;  ///< 1 (scalar) or 3 (RGB)
  double min;    ///< inclusive valid range
  double max;
  std::string_view meaning;
};

struct ModelInfo {
  std::string_view name;  ///< as written in JSON specs and SVBRDF manifests
  std::span<const ParamInfo> params;
  bool isotropic;
  /// Total number of scalar values (RGB parameters count three).
  int value_count() const;
};

/// rho = albedo / pi.
struct Lambertian {
  Rgb albedo = Rgb::Constant(0.5);

  static const ModelInfo& info();
  static Lambertian from_values(std::span<const double> v);
  void to_values(std::span<double> v) const;

  Rgb eval(const Vec3& wi, const Vec3& wo) const {
    if (wi.z() <= 0.0 || wo.z() <= 0.0) return Rgb::Zero();
    return albedo * kInvPi;
  }
};

/// The isotropic Cook-Torrance model of the ink basis (paper Sec. 3):
///   rho = kd / pi + ks * D(h) F(wi.h) G(wi, wo) / (4 cos(theta_i) cos(theta_o))
/// with D the normalized isotropic Beckmann distribution of RMS slope alpha,
/// F Schlick's Fresnel with normal-incidence reflectance f0, and G the
/// Cook-Torrance V-groove term min(1, 2(n.h)(n.wo)/(wo.h), 2(n.h)(n.wi)/(wo.h)).
/// With this normalization ks * f0 is the specular albedo of a smooth surface
/// at normal incidence.
struct CookTorrance {
  Rgb kd = Rgb::Constant(0.1);
  Rgb ks = Rgb::Constant(0.5);
  double alpha = 0.2;
  double f0 = 0.9;

  static const ModelInfo& info();
  static CookTorrance from_values(std::span<const double> v);
  void to_values(std::span<double> v) const;

  Rgb eval(const Vec3& wi, const Vec3& wo) const {
    const double v[8] = {kd[0], kd[1], kd[2], ks[0], ks[1], ks[2], alpha, f0};
    return cook_torrance(v, wi, wo);
  }

  /// What the model needs of a direction pair whatever its parameters, so
  /// that lobes of a mixture (the ink basis on one facet) share it.
  struct PairGeometry {
    bool lit = false;  ///< both directions above the surface
    double nh2 = 0.0, tan2 = 0.0, oh = 0.0;
    double g_over_4cc = 0.0;  ///< G / (4 cos(theta_i) cos(theta_o))

    static PairGeometry of(const Vec3& wi, const Vec3& wo) { return about(Vec3::UnitZ(), wi, wo); }

    /// The same for a surface of normal `n`, directions in any frame: the
    /// isotropic model depends on the frame only through these dot products.
    static PairGeometry about(const Vec3& n, const Vec3& wi, const Vec3& wo) {
      PairGeometry p;
      const double ci = n.dot(wi), co = n.dot(wo);
      if (ci <= 0.0 || co <= 0.0) return p;
      const Vec3 h = (wi + wo).normalized();
      const double nh = n.dot(h);
      p.lit = true;
      p.oh = wo.dot(h);
      p.nh2 = nh * nh;
      p.tan2 = (1.0 - p.nh2) / p.nh2;
      p.g_over_4cc = std::min({1.0, 2.0 * nh * co / p.oh, 2.0 * nh * ci / p.oh}) / (4.0 * ci * co);
      return p;
    }
  };

  /// D F G / (4 cos cos), the factor of ks, for parameters of any scalar type.
  template <typename T>
  static T specular(const T& alpha, const T& f0, const PairGeometry& p) {
    using std::exp;
    const T a2 = alpha * alpha;
    const T d = exp(-p.tan2 / a2) / (kPi * a2 * p.nh2 * p.nh2);  // Beckmann, normalized
    return d * schlick_fresnel(f0, p.oh) * p.g_over_4cc;
  }

  Rgb eval(const PairGeometry& p) const {
    if (!p.lit) return Rgb::Zero();
    return kd * kInvPi + ks * specular(alpha, f0, p);
  }

  /// The model for parameters of any scalar type (e.g. Ceres jets, for
  /// fitting) in the order kd (3), ks (3), alpha, f0; directions fixed.
  template <typename T>
  static Eigen::Array<T, 3, 1> cook_torrance(const T* v, const Vec3& wi, const Vec3& wo) {
    const PairGeometry p = PairGeometry::of(wi, wo);
    if (!p.lit) return Eigen::Array<T, 3, 1>::Constant(T(0.0));
    const T spec = specular(v[6], v[7], p);
    Eigen::Array<T, 3, 1> out;
    for (int c = 0; c < 3; ++c) out[c] = v[c] * kInvPi + v[3 + c] * spec;
    return out;
  }
};

/// Anisotropic microfacet model with a Lambertian diffuse term:
///   rho = kd / pi + D(h) F(wi.h) G2(wi, wo) / (4 cos(theta_i) cos(theta_o))
/// D is Beckmann ("anisotropic Gaussian NDF", paper Fig. 10) or GGX with
/// roughness alpha_x along the tangent and alpha_y along the bitangent; F is
/// Schlick's Fresnel with RGB f0; G2 is Smith's height-correlated masking-
/// shadowing 1 / (1 + Lambda(wi) + Lambda(wo)).
template <typename Distribution>
struct Microfacet {
  Rgb kd = Rgb::Constant(0.1);
  Rgb f0 = Rgb::Constant(0.9);
  double alpha_x = 0.2;
  double alpha_y = 0.2;

  static const ModelInfo& info();
  static Microfacet from_values(std::span<const double> v);
  void to_values(std::span<double> v) const;

  Rgb eval(const Vec3& wi, const Vec3& wo) const {
    const double ci = wi.z(), co = wo.z();
    if (ci <= 0.0 || co <= 0.0) return Rgb::Zero();
    const Vec3 h = (wi + wo).normalized();
    const Distribution d(alpha_x, alpha_y);
    const double g2 = 1.0 / (1.0 + d.lambda(wi) + d.lambda(wo));
    const double spec = d.D(h) * g2 / (4.0 * ci * co);
    return kd * kInvPi + schlick_fresnel(f0, wo.dot(h)) * spec;
  }
};

template <>
const ModelInfo& Microfacet<BeckmannDistribution>::info();
template <>
const ModelInfo& Microfacet<GgxDistribution>::info();
extern template struct Microfacet<BeckmannDistribution>;
extern template struct Microfacet<GgxDistribution>;

using BeckmannMicrofacet = Microfacet<BeckmannDistribution>;
using GgxMicrofacet = Microfacet<GgxDistribution>;

/// Ward's anisotropic model (Ward 1992, as used by Ngan et al. 2005):
///   rho = kd / pi + ks exp(-tan^2(theta_h) (cos^2(phi_h)/ax^2 + sin^2(phi_h)/ay^2))
///                   / (4 pi ax ay sqrt(cos(theta_i) cos(theta_o))).
struct Ward {
  Rgb kd = Rgb::Constant(0.1);
  Rgb ks = Rgb::Constant(0.1);
  double alpha_x = 0.2;
  double alpha_y = 0.2;

  static const ModelInfo& info();
  static Ward from_values(std::span<const double> v);
  void to_values(std::span<double> v) const;

  Rgb eval(const Vec3& wi, const Vec3& wo) const {
    const double ci = wi.z(), co = wo.z();
    if (ci <= 0.0 || co <= 0.0) return Rgb::Zero();
    const Vec3 h = wi + wo;  // unnormalized: the exponent is scale-free
    const double e = (h.x() * h.x() / (alpha_x * alpha_x) + h.y() * h.y() / (alpha_y * alpha_y)) / (h.z() * h.z());
    const double spec = std::exp(-e) / (4.0 * kPi * alpha_x * alpha_y * std::sqrt(ci * co));
    return kd * kInvPi + ks * spec;
  }
};

}  // namespace biscale
