#pragma once
// A BRDF tabulated on (theta, phi) grids of incident and outgoing directions,
// with interpolated evaluation. Any BRDF can be baked into one.
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "biscale/core/angular_domain.hpp"

namespace biscale {

class TabulatedBrdf {
 public:
  /// Values rho (linear RGB, no cosine) at the grid cell centres; entry
  /// (o * incident.size() + i) holds rho(wi_i, wo_o). Throws biscale::Error on
  /// a size mismatch or a negative or non-finite value.
  TabulatedBrdf(ThetaPhiGrid incident, ThetaPhiGrid outgoing, std::vector<Eigen::Array3f> values);

  /// Samples `rho` at the cell centres of the two grids.
  static TabulatedBrdf bake(const std::function<Rgb(const Vec3&, const Vec3&)>& rho, ThetaPhiGrid incident,
                            ThetaPhiGrid outgoing);

  /// Quadrilinear interpolation in (theta_i, phi_i, theta_o, phi_o): phi wraps
  /// around, theta is clamped to the first and last rows.
  Rgb eval(const Vec3& wi, const Vec3& wo) const;

  const ThetaPhiGrid& incident_grid() const { return table_->incident; }
  const ThetaPhiGrid& outgoing_grid() const { return table_->outgoing; }
  const std::vector<Eigen::Array3f>& values() const { return table_->values; }

  /// OpenEXR file, documented in docs/formats.md ("tabulated BRDF").
  static TabulatedBrdf read(const std::filesystem::path& path);
  void write(const std::filesystem::path& path) const;

 private:
  struct Table {
    ThetaPhiGrid incident, outgoing;
    std::vector<Eigen::Array3f> values;
  };
  std::shared_ptr<const Table> table_;  // immutable, so copies share it
};

}  // namespace biscale
