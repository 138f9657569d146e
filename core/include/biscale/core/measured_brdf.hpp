#pragma once
// Measured isotropic BRDFs read from public file formats.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "biscale/core/geometry.hpp"

namespace biscale {

/// An isotropic RGB BRDF of the RGL material database (Dupuy & Jakob 2018),
/// in its "tensor_file" .bsdf format. The reflectance is stored in the warped
/// parameterization of visible-normal sampling, so evaluation maps (wi, wo)
/// through the inverse of that warp before interpolating the RGB table and
/// multiplies by NDF / (4 sigma) when the file's `jacobian` flag is set. The
/// tables hold rho cos(theta_o) (the reference renderer's cosine-weighted
/// convention), which eval() divides out. wi plays the role of the
/// measurement's illumination direction (the format's theta_i).
class RglBrdf {
 public:
  /// Throws biscale::Error naming the file and the field that is wrong
  /// (magic, version, a missing or mistyped field, an anisotropic or spectral
  /// file, data outside the file).
  static RglBrdf read(const std::filesystem::path& path);

  Rgb eval(const Vec3& wi, const Vec3& wo) const;
  const std::string& description() const;

  struct Data;

 private:
  explicit RglBrdf(std::shared_ptr<const Data> d) : data_(std::move(d)) {}
  std::shared_ptr<const Data> data_;
};

/// An isotropic BRDF in the MERL binary format (Matusik et al. 2003): three
/// int32 dimensions (90, 90, 180) then R, G and B blocks of doubles indexed by
/// (theta_half, theta_diff, phi_diff) with theta_half sampled as
/// sqrt(theta_h / (pi/2)) and the channel scales 1/1500, 1.15/1500, 1.66/1500.
/// Lookups are nearest-bin, as in the reference reader; negative (missing)
/// entries read as zero.
class MerlBrdf {
 public:
  static constexpr int kThetaHalf = 90, kThetaDiff = 90, kPhiDiff = 180;
  static constexpr double kScale[3] = {1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0};

  static MerlBrdf read(const std::filesystem::path& path);
  Rgb eval(const Vec3& wi, const Vec3& wo) const;

 private:
  explicit MerlBrdf(std::shared_ptr<const std::vector<double>> d) : data_(std::move(d)) {}
  std::shared_ptr<const std::vector<double>> data_;
};

}  // namespace biscale
