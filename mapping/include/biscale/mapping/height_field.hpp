#pragma once
// The small-scale geometry of a bi-scale patch (paper Sec. 3): (N_h + 1)^2
// heights on a square grid of pitch p (millimetres), two triangular facets
// per cell, N_f = 2 N_h^2 facets.
//
// Vertex (i, j), i along +x and j along +y, sits at (i p, j p, h(i, j)).
// Cell (i, j) is split along its diagonal from vertex (i, j) to (i + 1, j + 1):
// facet 2 (j N_h + i) is the triangle (i, j), (i + 1, j), (i + 1, j + 1)
// (below the diagonal) and facet 2 (j N_h + i) + 1 is (i, j), (i + 1, j + 1),
// (i, j + 1) (above it); both wind counter-clockwise seen from +z, so their
// normals point up.
//
// Tiled periodically (an area of one BRDF), a patch must have equal heights
// on opposite edges (h(0, j) = h(N_h, j), h(i, 0) = h(i, N_h)), or tiling
// would leave walls. A patch in a tilted shading frame (Sec. 4.2) is an area
// of one rotated BRDF: its mean plane rises by a constant `ramp` over each
// period, h(N_h, j) = h(0, j) + ramp.x_mm and h(i, N_h) = h(i, 0) + ramp.y_mm,
// and it tiles with each copy shifted up by the ramps it is away from the
// first. Its relief (heights above the mean plane) is what the printer's
// height range limits.
#include <array>
#include <vector>

#include "biscale/core/geometry.hpp"

namespace biscale::mapping {

/// The height gained over one period along x and along y (mm).
struct Ramp {
  double x_mm = 0.0, y_mm = 0.0;
};

struct PatchGeometry {
  int n_h = 5;             ///< cells per side
  double pitch_mm = 0.14;  ///< grid spacing: a 0.7 mm patch by default
  int facet_count() const { return 2 * n_h * n_h; }
};

class HeightField {
 public:
  /// Throws biscale::Error for a bad geometry or a height count other than
  /// (n_h + 1)^2 (row-major, index j (n_h + 1) + i).
  HeightField(PatchGeometry geometry, std::vector<double> heights);
  static HeightField flat(PatchGeometry geometry);

  const PatchGeometry& geometry() const { return geometry_; }
  int n() const { return geometry_.n_h; }
  double pitch() const { return geometry_.pitch_mm; }
  double size_mm() const { return geometry_.n_h * geometry_.pitch_mm; }
  const std::vector<double>& heights() const { return heights_; }
  double height(int i, int j) const { return heights_[std::size_t(j * (n() + 1) + i)]; }
  double max_height() const;
  double min_height() const;
  /// h(N_h, 0) - h(0, 0) and h(0, N_h) - h(0, 0); zero within 1e-12 mm.
  Ramp ramp() const;
  /// Whether opposite edges differ by the ramp (within 1e-12 mm) everywhere,
  /// as tiling needs; a ramp of zero is plain periodicity.
  bool is_periodic() const;
  /// The height of vertex (i, j) above the mean plane through vertex (0, 0)
  /// that rises by the ramp over a period; the height itself when the ramp is zero.
  double relief(int i, int j) const;
  double max_relief() const;
  double min_relief() const;

  int facet_count() const { return 2 * n() * n(); }
  /// The grid indices (i, j) of the facet's vertices, in facet_vertices' order.
  std::array<std::array<int, 2>, 3> facet_vertex_indices(int facet) const;
  /// Vertices in millimetres, counter-clockwise from +z.
  std::array<Vec3, 3> facet_vertices(int facet) const;
  Vec3 facet_normal(int facet) const;
  double facet_area(int facet) const;

 private:
  PatchGeometry geometry_;
  std::vector<double> heights_;
};

/// A frame whose normal is `n` (tangent: +x projected, or +y when n is
/// nearly along x); for the isotropic facet BRDFs any tangent serves.
ShadingFrame facet_frame(const Vec3& n);

}  // namespace biscale::mapping
