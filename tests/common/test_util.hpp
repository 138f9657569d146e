#pragma once
// Helpers shared by every test program.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <random>
#include <string>

#include "biscale/core/error.hpp"
#include "biscale/core/geometry.hpp"

namespace biscale::test {

inline std::filesystem::path samples_dir() { return BISCALE_SAMPLES_DIR; }

/// A fresh empty directory under the system temp dir, removed at scope exit.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() / ("biscale_test_" + std::string(info->test_suite_name()) + "_" +
                                                      info->name() + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

/// A uniformly random direction in the upper hemisphere with z >= min_z.
inline Vec3 random_upper(std::mt19937& rng, double min_z = 0.02) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double z = min_z + (1.0 - min_z) * u(rng);
  const double phi = 2.0 * kPi * u(rng);
  const double r = std::sqrt(1.0 - z * z);
  return {r * std::cos(phi), r * std::sin(phi), z};
}

/// Relative difference of two RGB values, against the larger's magnitude.
inline double rel_diff(const Rgb& a, const Rgb& b) {
  const double scale = std::max(a.abs().maxCoeff(), b.abs().maxCoeff());
  return scale == 0.0 ? 0.0 : (a - b).abs().maxCoeff() / scale;
}

/// The message of the biscale::Error that `f` throws, or "no error".
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

/// Directional albedo, the integral of rho(wi, wo) cos(theta_i) over wi, by a
/// midpoint rule on an nt x np (theta, phi) grid; works for any BRDF-like type.
template <typename B>
Rgb directional_albedo(const B& brdf, const Vec3& wo, int nt, int np) {
  Rgb sum = Rgb::Zero();
  const double dt = 0.5 * kPi / nt, dp = 2.0 * kPi / np;
  for (int it = 0; it < nt; ++it) {
    const double t = (it + 0.5) * dt;
    for (int ip = 0; ip < np; ++ip)
      sum += brdf.eval(from_spherical(t, (ip + 0.5) * dp), wo) * std::cos(t) * std::sin(t) * dt * dp;
  }
  return sum;
}

}  // namespace biscale::test
