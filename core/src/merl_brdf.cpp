#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/measured_brdf.hpp"

namespace biscale {

MerlBrdf MerlBrdf::read(const std::filesystem::path& path) {
  const std::string bytes = read_text_file(path);
  const std::string where = path.string();
  constexpr std::size_t n = std::size_t(kThetaHalf) * kThetaDiff * kPhiDiff;
  if (bytes.size() < 12) throw Error(where + ": too short for a MERL BRDF header");
  std::int32_t dims[3];
  std::memcpy(dims, bytes.data(), sizeof dims);
  if (dims[0] != kThetaHalf || dims[1] != kThetaDiff || dims[2] != kPhiDiff)
    throw Error(where + ": MERL header dimensions are " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) +
                " x " + std::to_string(dims[2]) + ", expected 90 x 90 x 180");
  if (bytes.size() != 12 + 3 * n * sizeof(double))
    throw Error(where + ": file is " + std::to_string(bytes.size()) + " bytes, expected " +
                std::to_string(12 + 3 * n * sizeof(double)) + " for a MERL BRDF (truncated?)");
  auto data = std::make_shared<std::vector<double>>(3 * n);
  std::memcpy(data->data(), bytes.data() + 12, 3 * n * sizeof(double));
  for (std::size_t k = 0; k < data->size(); ++k)
    if (!std::isfinite((*data)[k])) throw Error(where + ": entry " + std::to_string(k) + " is not finite");
  return MerlBrdf(std::move(data));
}

Rgb MerlBrdf::eval(const Vec3& wi, const Vec3& wo) const {
  if (wi.z() <= 0.0 || wo.z() <= 0.0) return Rgb::Zero();
  // Rusinkiewicz's half/difference angles: rotate wi so that the half vector
  // becomes +Z; the difference vector is wi in that frame.
  const Vec3 h = (wi + wo).normalized();
  const double theta_h = std::acos(std::clamp(h.z(), -1.0, 1.0));
  const double phi_h = std::atan2(h.y(), h.x());
  const Vec3 d = Eigen::AngleAxisd(-theta_h, Vec3::UnitY()) * (Eigen::AngleAxisd(-phi_h, Vec3::UnitZ()) * wi);
  const double theta_d = std::acos(std::clamp(d.z(), -1.0, 1.0));
  double phi_d = std::atan2(d.y(), d.x());
  if (phi_d < 0.0) phi_d += kPi;  // reciprocity: phi_d and phi_d + pi coincide

  const int ih = std::clamp(int(std::sqrt(theta_h / (0.5 * kPi)) * kThetaHalf), 0, kThetaHalf - 1);
  const int id = std::clamp(int(theta_d / (0.5 * kPi) * kThetaDiff), 0, kThetaDiff - 1);
  const int ip = std::clamp(int(phi_d / kPi * kPhiDiff), 0, kPhiDiff - 1);
  const std::size_t n = std::size_t(kThetaHalf) * kThetaDiff * kPhiDiff;
  const std::size_t k = std::size_t(ip) + std::size_t(id) * kPhiDiff + std::size_t(ih) * kPhiDiff * kThetaDiff;
  const auto& v = *data_;
  return Rgb(std::max(0.0, v[k] * kScale[0]), std::max(0.0, v[k + n] * kScale[1]),
             std::max(0.0, v[k + 2 * n] * kScale[2]));
}

}  // namespace biscale
