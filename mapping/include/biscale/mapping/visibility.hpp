#pragma once
// Visibility on a bi-scale patch (paper Eqs. 3, 4 and 12-14): V(p, w) by exact
// ray / height-field intersection, the bidirectional facet visibility
// function (BFVF) gamma_f(wi, wo) and the visible projected area A(wo).
#include <array>
#include <cstdint>
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/mapping/height_field.hpp"

namespace biscale::mapping {

/// How a height field continues beyond its grid.
enum class Boundary {
  periodic,  ///< tiled in x and y (each copy raised by the ramps it is away): an area of one BRDF
  open,      ///< nothing beyond: rays leaving the grid's footprint escape
};

/// V(p, w) against a height field. The ray from p towards w (w.z > 0) is
/// walked cell by cell over the grid (2D DDA; over the infinite tiling when
/// periodic) and tested against both facets of each cell until it rises above
/// the highest vertex (of the relief, above the mean plane, when periodic)
/// or, when open, leaves the footprint. Periodic, a ray that does not climb
/// the mean plane is blocked.
class RayCaster {
 public:
  /// Throws biscale::Error for a periodic boundary unless opposite edges
  /// match up to the field's ramp.
  RayCaster(const HeightField& field, Boundary boundary);
  /// True when nothing blocks the ray (p on the surface, w a unit vector).
  bool visible(const Vec3& p, const Vec3& w) const;

 private:
  Boundary boundary_;
  Ramp ramp_;  // zero when open
  int n_;
  double pitch_, size_, top_;
  // Each facet's vertices (facet_vertices) and its two edges from the
  // first, cached for the inner loop.
  struct Triangle {
    std::array<Vec3, 3> v;
    Vec3 e1, e2;
  };
  std::vector<Triangle> triangles_;
  std::vector<double> cell_top_;  // highest vertex of each cell
};

struct VisibilityOptions {
  /// Stratification of each facet: k^2 sample points, the centroids of the
  /// k^2 congruent triangles of its k-fold edge subdivision.
  int subdivisions = 24;
  /// Throws biscale::Error unless subdivisions is 1 to 64.
  void validate() const;
};

/// A pair (wi, wo) of a domain that some of a facet's sample points see in
/// both directions: `pair` indexes the domain (o * Ni + i), `fraction` is
/// gamma_f / A(f) there.
struct VisiblePair {
  std::uint32_t pair;
  float fraction;
};

/// A patch's explicit neighbours: an open height field holding the patch
/// with its cell (0, 0) at cell (cell_i, cell_j), the patch's vertices equal
/// to its own (whole-surface mapping, paper Sec. 4.3).
struct Surroundings {
  HeightField field;
  int cell_i = 0, cell_j = 0;
};

/// The facets' sample points and which of them see each direction of a
/// domain; what depends only on the geometry, computed once per height field.
class FacetVisibility {
 public:
  /// The patch tiled periodically (an area of one BRDF).
  FacetVisibility(const HeightField& field, const AngularDomain& domain, const VisibilityOptions& options = {});
  /// The patch among explicit neighbours: rays are cast against
  /// `surroundings`. Throws biscale::Error when the patch does not fit in
  /// them or its heights differ from theirs.
  FacetVisibility(const HeightField& field, const Surroundings& surroundings, const AngularDomain& domain,
                  const VisibilityOptions& options = {});
  /// Visibility that ignores shadowing and masking: every sample point sees
  /// every direction and pair, all fractions are 1 (back-facing ones drop out
  /// by the cosines of Eq. 2, whatever the heights), as the initialization of
  /// BRDF mapping assumes.
  static FacetVisibility unoccluded(const HeightField& field, const AngularDomain& domain);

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
  int facet_count() const { return facets_; }
  std::size_t incident_count() const { return in_count_; }
  std::size_t outgoing_count() const { return out_count_; }
  /// The pairs facet f sees (gamma_f > 0), in increasing pair order.
  const std::vector<VisiblePair>& visible_pairs(int facet) const { return pairs_[std::size_t(facet)]; }

 private:
  FacetVisibility() = default;
  void compute(const HeightField& field, const RayCaster& caster, const Vec3& offset, const AngularDomain& domain,
               const VisibilityOptions& options);
  // Which sample points see a direction: `words_` 64-bit words, one bit per
  // point, at [(facet * count + direction) * words_].
  const std::uint64_t* in_mask(int facet, std::size_t i) const {
    return &in_[(std::size_t(facet) * in_count_ + i) * words_];
  }
  const std::uint64_t* out_mask(int facet, std::size_t o) const {
    return &out_[(std::size_t(facet) * out_count_ + o) * words_];
  }
  int facets_ = 0, samples_ = 0;
  std::size_t in_count_ = 0, out_count_ = 0, words_ = 0;
  std::vector<std::uint64_t> in_, out_;
  std::vector<double> area_, projected_area_;
  std::vector<std::vector<VisiblePair>> pairs_;
};

}  // namespace biscale::mapping
