#pragma once
// Visibility on a bi-scale patch (paper Eqs. 3, 4 and 12-14): V(p, w) by exact
// ray / height-field intersection, the bidirectional facet visibility
// function (BFVF) gamma_f(wi, wo) and the visible projected area A(wo).
#include <cstdint>
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/mapping/height_field.hpp"

namespace biscale::mapping {

/// V(p, w) against the patch tiled periodically in x and y (an area of one
/// BRDF). The ray from p towards w (w.z > 0) is walked cell by cell over the
/// infinite tiling (2D DDA) and tested against both facets of each cell until
/// it rises above the highest vertex.
class PeriodicRayCaster {
 public:
  /// Throws biscale::Error unless the height field is periodic.
  explicit PeriodicRayCaster(const HeightField& field);
  /// True when nothing blocks the ray (p on the surface, w a unit vector).
  bool visible(const Vec3& p, const Vec3& w) const;

 private:
  const HeightField& field_;
  double top_;
};

struct VisibilityOptions {
  /// Stratification of each facet: k^2 sample points, the centroids of the
  /// k^2 congruent triangles of its k-fold edge subdivision.
  int subdivisions = 24;
};

/// The facets' sample points and which of them see each direction of a
/// domain; what depends only on the geometry, computed once per height field.
class FacetVisibility {
 public:
  FacetVisibility(const HeightField& field, const AngularDomain& domain, const VisibilityOptions& options = {});

  /// Eq. 4: the area of facet f (mm^2) visible along both incident direction
  /// i and outgoing direction o of the domain.
  double gamma(int facet, std::size_t i, std::size_t o) const;
  /// Eq. 3: the visible projected area of all facets along outgoing
  /// direction o (mm^2).
  double projected_area(std::size_t o) const { return projected_area_[o]; }
  /// The fraction of facet f's sample points that see incident direction i
  /// (or outgoing direction o); zero for directions behind the facet.
  double fraction_in(int facet, std::size_t i) const;
  double fraction_out(int facet, std::size_t o) const;
  int samples_per_facet() const { return samples_; }

 private:
  using Mask = std::vector<std::uint64_t>;  // one bit per sample point
  int facets_ = 0, samples_ = 0;
  std::size_t in_count_ = 0, out_count_ = 0;
  std::vector<Mask> in_, out_;  // [facet * count + direction]
  std::vector<double> area_, projected_area_;
};

}  // namespace biscale::mapping
