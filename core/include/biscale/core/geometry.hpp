#pragma once
// Directions, spherical coordinates and shading frames.
//
// Conventions (docs/conventions.md): right-handed frames, +Z is the surface
// normal, every direction points away from the surface, angles in radians,
// theta measured from +Z, phi from +X towards +Y.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace biscale {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
/// Linear-light RGB.
using Rgb = Eigen::Array3d;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kInvPi = 1.0 / kPi;

struct Spherical {
  double theta = 0.0;  ///< polar angle from +Z, radians
  double phi = 0.0;    ///< azimuth from +X towards +Y, radians, in (-pi, pi]
};

Vec3 from_spherical(double theta, double phi);
inline Vec3 from_spherical(const Spherical& s) { return from_spherical(s.theta, s.phi); }
/// `v` need not be normalized; the zero vector maps to theta = phi = 0.
Spherical to_spherical(const Vec3& v);

/// A local shading frame: tangent, bitangent and normal as orthonormal columns
/// of a right-handed rotation (t, b, n) from local to world coordinates.
class ShadingFrame {
 public:
  /// The identity frame: t = +X, b = +Y, n = +Z.
  ShadingFrame() : rotation_(Mat3::Identity()) {}

  /// Builds a frame from a normal and a tangent. The tangent is projected onto
  /// the plane orthogonal to the normal (Gram-Schmidt), so a slightly
  /// non-orthogonal tangent is accepted; the bitangent is n x t.
  /// Throws biscale::Error when the normal is zero or the tangent is
  /// (nearly) parallel to it.
  static ShadingFrame from_normal_tangent(const Vec3& normal, const Vec3& tangent);

  /// A frame from an arbitrary rotation matrix (columns t, b, n); the matrix
  /// must be orthonormal with determinant +1 (asserted).
  static ShadingFrame from_rotation(const Mat3& local_to_world);

  const Mat3& local_to_world() const { return rotation_; }
  Vec3 tangent() const { return rotation_.col(0); }
  Vec3 bitangent() const { return rotation_.col(1); }
  Vec3 normal() const { return rotation_.col(2); }

  Vec3 to_local(const Vec3& world) const { return rotation_.transpose() * world; }
  Vec3 to_world(const Vec3& local) const { return rotation_ * local; }

 private:
  explicit ShadingFrame(const Mat3& r) : rotation_(r) {}
  Mat3 rotation_;
};

/// Rotation by `angle` radians about a unit axis (right-hand rule).
Mat3 rotation_about(const Vec3& axis, double angle);

}  // namespace biscale
