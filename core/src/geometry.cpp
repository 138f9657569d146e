#include "biscale/core/geometry.hpp"

#include <cmath>

#include "biscale/core/check.hpp"
#include "biscale/core/error.hpp"

namespace biscale {

Vec3 from_spherical(double theta, double phi) {
  const double s = std::sin(theta);
  return {s * std::cos(phi), s * std::sin(phi), std::cos(theta)};
}

Spherical to_spherical(const Vec3& v) {
  const double r = v.norm();
  if (r == 0.0) return {};
  // atan2 of the in-plane length keeps full precision near the poles, where
  // acos(z) would not.
  const double rho = std::hypot(v.x(), v.y());
  return {std::atan2(rho, v.z()), std::atan2(v.y(), v.x())};
}

ShadingFrame ShadingFrame::from_normal_tangent(const Vec3& normal, const Vec3& tangent) {
  const double nn = normal.norm();
  if (!(nn > 0.0) || !std::isfinite(nn)) throw Error("shading frame: the normal is zero or not finite");
  const Vec3 n = normal / nn;
  Vec3 t = tangent - tangent.dot(n) * n;
  const double tn = t.norm();
  if (!(tn > 1e-6 * std::max(1.0, tangent.norm())) || !std::isfinite(tn))
    throw Error("shading frame: the tangent is zero or parallel to the normal");
  t /= tn;
  Mat3 r;
  r.col(0) = t;
  r.col(1) = n.cross(t);
  r.col(2) = n;
  return ShadingFrame(r);
}

ShadingFrame ShadingFrame::from_rotation(const Mat3& local_to_world) {
  BISCALE_CHECK_LT((local_to_world.transpose() * local_to_world - Mat3::Identity()).norm(), 1e-9);
  BISCALE_CHECK_GT(local_to_world.determinant(), 0.0);
  return ShadingFrame(local_to_world);
}

Mat3 rotation_about(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

}  // namespace biscale
