#pragma once
// Microfacet normal distributions, Smith masking and Schlick Fresnel.
//
// Every distribution D is normalized so that the projected microfacet area
// covers the macro surface once: integral of D(h) (n.h) dw_h = 1 over the
// hemisphere. Directions are in the local frame (+Z the normal).
#include <algorithm>
#include <cmath>

#include "biscale/core/geometry.hpp"

namespace biscale {

/// Anisotropic Beckmann ("anisotropic Gaussian") distribution with RMS slopes
/// alpha_x along the tangent (+X) and alpha_y along the bitangent (+Y):
///   D(h) = exp(-(hx^2/ax^2 + hy^2/ay^2) / hz^2) / (pi ax ay hz^4).
class BeckmannDistribution {
 public:
  BeckmannDistribution(double alpha_x, double alpha_y) : ax_(alpha_x), ay_(alpha_y) {}
  explicit BeckmannDistribution(double alpha) : BeckmannDistribution(alpha, alpha) {}

  double D(const Vec3& h) const {
    if (h.z() <= 0.0) return 0.0;
    const double z2 = h.z() * h.z();
    const double e = (h.x() * h.x() / (ax_ * ax_) + h.y() * h.y() / (ay_ * ay_)) / z2;
    return std::exp(-e) / (kPi * ax_ * ay_ * z2 * z2);
  }

  /// Smith's Lambda for the Beckmann distribution, exact (erfc form).
  double lambda(const Vec3& w) const {
    const double s = std::sqrt(w.x() * w.x() * ax_ * ax_ + w.y() * w.y() * ay_ * ay_);
    if (s == 0.0) return 0.0;
    const double a = w.z() / s;
    return 0.5 * (std::exp(-a * a) / (a * std::sqrt(kPi)) - std::erfc(a));
  }

  /// Smith masking of one direction, in [0, 1].
  double G1(const Vec3& w) const { return w.z() > 0.0 ? 1.0 / (1.0 + lambda(w)) : 0.0; }

  double alpha_x() const { return ax_; }
  double alpha_y() const { return ay_; }

 private:
  double ax_, ay_;
};

/// Anisotropic GGX (Trowbridge-Reitz) distribution:
///   D(h) = 1 / (pi ax ay (hx^2/ax^2 + hy^2/ay^2 + hz^2)^2).
class GgxDistribution {
 public:
  GgxDistribution(double alpha_x, double alpha_y) : ax_(alpha_x), ay_(alpha_y) {}
  explicit GgxDistribution(double alpha) : GgxDistribution(alpha, alpha) {}

  double D(const Vec3& h) const {
    if (h.z() <= 0.0) return 0.0;
    const double q = h.x() * h.x() / (ax_ * ax_) + h.y() * h.y() / (ay_ * ay_) + h.z() * h.z();
    return 1.0 / (kPi * ax_ * ay_ * q * q);
  }

  double lambda(const Vec3& w) const {
    const double t2 = (w.x() * w.x() * ax_ * ax_ + w.y() * w.y() * ay_ * ay_) / (w.z() * w.z());
    return 0.5 * (std::sqrt(1.0 + t2) - 1.0);
  }

  double G1(const Vec3& w) const { return w.z() > 0.0 ? 1.0 / (1.0 + lambda(w)) : 0.0; }

  double alpha_x() const { return ax_; }
  double alpha_y() const { return ay_; }

 private:
  double ax_, ay_;
};

/// Schlick's approximation of the Fresnel reflectance, F0 at normal incidence.
template <typename T>
T schlick_fresnel(const T& f0, double cos_theta) {
  const double m = std::clamp(1.0 - cos_theta, 0.0, 1.0);
  const double m2 = m * m;
  return f0 + (1.0 - f0) * (m2 * m2 * m);
}

}  // namespace biscale
