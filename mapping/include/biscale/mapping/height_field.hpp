#pragma once
// The small-scale geometry of a bi-scale patch (paper Sec. 3): (N_h + 1)^2
// heights on a square grid of pitch p (millimetres), two triangular facets
// per cell, N_f = 2 N_h^2 facets.
//
// Vertex (i, j), i along +x and j along +y, sits at (i p, j p, h(i, j)).
// Cell (i, j) is split along one of its diagonals into facets 2 (j N_h + i)
// and 2 (j N_h + i) + 1 (cell_facet_corners); both wind counter-clockwise
// seen from +z, so their normals point up. The paper splits every cell along
// its rising diagonal, from vertex (i, j) to (i + 1, j + 1). A patch turned by
// a quarter turn has every cell split along the other, falling one: which
// diagonal a rotated patch takes is the one that its resampling (Sec. 4.2)
// changes least, so each cell records its own.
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
#include <cstdint>
#include <vector>

#include "biscale/core/geometry.hpp"

namespace biscale::mapping {

/// The height gained over one period along x and along y (mm).
struct Ramp {
  double x_mm = 0.0, y_mm = 0.0;
};

/// How a cell is split into its two facets.
enum class Diagonal : std::uint8_t {
  rising = 0,   ///< from vertex (i, j) to (i + 1, j + 1): the paper's
  falling = 1,  ///< from vertex (i + 1, j) to (i, j + 1)
};
/// The corners (di, dj), each 0 or 1, of facet `k` (0 or 1) of a cell split
/// along `d`, counter-clockwise from +z. Rising: facet 0 is (0,0) (1,0) (1,1),
/// below the diagonal, facet 1 (0,0) (1,1) (0,1). Falling: facet 0 is
/// (0,0) (1,0) (0,1), facet 1 (1,0) (1,1) (0,1).
std::array<std::array<int, 2>, 3> cell_facet_corners(Diagonal d, int k);
/// The facet (0 or 1) of a cell split along `d` that holds the point (u, v)
/// of the cell, in cells from its corner (0, 0).
int cell_facet_at(Diagonal d, double u, double v);

struct PatchGeometry {
  int n_h = 5;             ///< cells per side
  double pitch_mm = 0.14;  ///< grid spacing: a 0.7 mm patch by default
  int facet_count() const { return 2 * n_h * n_h; }
};

class HeightField {
 public:
  /// Throws biscale::Error for a bad geometry or a height count other than
  /// (n_h + 1)^2 (row-major, index j (n_h + 1) + i). Every cell is split
  /// along `diagonal`.
  HeightField(PatchGeometry geometry, std::vector<double> heights, Diagonal diagonal = Diagonal::rising);
  /// Cell (i, j) split along diagonals[j n_h + i]; throws biscale::Error for a
  /// count other than n_h^2.
  HeightField(PatchGeometry geometry, std::vector<double> heights, std::vector<Diagonal> diagonals);
  static HeightField flat(PatchGeometry geometry, Diagonal diagonal = Diagonal::rising);
  /// The same cells and their diagonals with other heights (as heights()).
  HeightField with_heights(std::vector<double> heights) const;

  const PatchGeometry& geometry() const { return geometry_; }
  int n() const { return geometry_.n_h; }
  double pitch() const { return geometry_.pitch_mm; }
  double size_mm() const { return geometry_.n_h * geometry_.pitch_mm; }
  const std::vector<double>& heights() const { return heights_; }
  double height(int i, int j) const { return heights_[std::size_t(j * (n() + 1) + i)]; }
  /// Per cell, row-major (index j n_h + i).
  const std::vector<Diagonal>& diagonals() const { return diagonals_; }
  Diagonal diagonal(int i, int j) const { return diagonals_[std::size_t(j * n() + i)]; }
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
  std::vector<Diagonal> diagonals_;
};

/// A frame whose normal is `n` (tangent: +x projected, or +y when n is
/// nearly along x); for the isotropic facet BRDFs any tangent serves.
ShadingFrame facet_frame(const Vec3& n);

}  // namespace biscale::mapping
