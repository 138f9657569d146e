#pragma once
// The rotated BRDF rho(n, t, wi, wo) of paper Eq. 1: a BRDF placed in a local
// shading frame, evaluated with directions given in the global frame.
#include "biscale/core/brdf.hpp"

namespace biscale {

class RotatedBrdf {
 public:
  RotatedBrdf(Brdf brdf, ShadingFrame frame) : brdf_(std::move(brdf)), frame_(frame) {}

  /// rho_i(R^T wi, R^T wo) with R the frame's rotation; zero when either
  /// direction is below the local horizon.
  Rgb eval(const Vec3& wi, const Vec3& wo) const { return brdf_.eval(frame_.to_local(wi), frame_.to_local(wo)); }
  /// The integrand of Eq. 1 without the light: rho(n, t, wi, wo) (n . wi)+.
  Rgb eval_cosine(const Vec3& wi, const Vec3& wo) const {
    const Vec3 li = frame_.to_local(wi);
    return brdf_.eval(li, frame_.to_local(wo)) * std::max(li.z(), 0.0);
  }

  const Brdf& brdf() const { return brdf_; }
  const ShadingFrame& frame() const { return frame_; }

 private:
  Brdf brdf_;
  ShadingFrame frame_;
};

}  // namespace biscale
