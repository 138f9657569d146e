#pragma once
// Sampled angular domains for BRDF comparison and optimization.
//
// The paper samples each direction uniformly in (theta, phi): 10 x 40 cells
// over the upper hemisphere, 400 directions, so 160,000 (wi, wo) pairs
// (paper Sec. 6 "Performance"). Each sample sits at its cell centre and
// carries the cell's exact solid angle, so the weights of a full grid sum to
// 2 pi. Optimizers may use coarser grids or any weighted direction set.
#include <cstddef>
#include <vector>

#include "biscale/core/geometry.hpp"

namespace biscale {

/// A uniform (theta, phi) grid over the upper hemisphere.
struct ThetaPhiGrid {
  int n_theta = 10;
  int n_phi = 40;

  /// The paper's resolution, 10 x 40.
  static ThetaPhiGrid paper() { return {10, 40}; }

  int size() const { return n_theta * n_phi; }
  double theta_step() const { return 0.5 * kPi / n_theta; }
  double phi_step() const { return 2.0 * kPi / n_phi; }
  /// Index of sample (it, ip): it * n_phi + ip.
  int index(int it, int ip) const { return it * n_phi + ip; }
  double theta(int it) const { return (it + 0.5) * theta_step(); }
  double phi(int ip) const { return (ip + 0.5) * phi_step(); }
  Vec3 direction(int k) const { return from_spherical(theta(k / n_phi), phi(k % n_phi)); }
  /// Exact solid angle of the cell of theta row `it`.
  double solid_angle(int it) const;

  /// Throws biscale::Error unless both counts are >= 1 (and the grid is not absurdly large).
  void validate(const char* what) const;
  bool operator==(const ThetaPhiGrid&) const = default;
};

/// A set of unit directions with quadrature weights (solid angle, sr).
struct DirectionSet {
  std::vector<Vec3> directions;
  std::vector<double> weights;

  static DirectionSet from_grid(const ThetaPhiGrid& grid);
  std::size_t size() const { return directions.size(); }
};

/// The bidirectional domain: every pair of an incident and an outgoing
/// direction. Pair p = o * incident.size() + i; its weight is the product of
/// the two directions' weights.
struct AngularDomain {
  DirectionSet incident;
  DirectionSet outgoing;

  static AngularDomain from_grid(const ThetaPhiGrid& grid);
  /// The paper's 10 x 40 x 10 x 40 domain.
  static AngularDomain paper() { return from_grid(ThetaPhiGrid::paper()); }

  /// The grid's domain reduced by isotropy: for isotropic BRDFs (which depend
  /// on phi_o - phi_i only, and are even in it) every sum over from_grid(grid)
  /// equals the sum over this one, so relative errors agree exactly at a
  /// fraction of the cost. Incident directions: one per theta row, at the
  /// grid's first phi, weighted by the whole ring; outgoing: the phi
  /// differences 0..pi of the grid, the interior ones weighted twice.
  static AngularDomain isotropic_reduction(const ThetaPhiGrid& grid);

  std::size_t pair_count() const { return incident.size() * outgoing.size(); }
  /// Where pair (incident i, outgoing o) is in every per-pair array: outgoing
  /// major, so one outgoing direction's pairs are contiguous.
  std::size_t pair_index(std::size_t i, std::size_t o) const { return o * incident.size() + i; }
  /// Incident and outgoing directions and weights are the same set (as on
  /// from_grid's domains): pair (i, o) then has a mirror pair (o, i) of the
  /// same weight, which reciprocal models share work across.
  bool symmetric() const { return incident.directions == outgoing.directions && incident.weights == outgoing.weights; }
  double pair_weight(std::size_t i, std::size_t o) const { return incident.weights[i] * outgoing.weights[o]; }
};

}  // namespace biscale
