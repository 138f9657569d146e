#include "biscale/mapping/height_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "biscale/core/error.hpp"

namespace biscale::mapping {

std::array<std::array<int, 2>, 3> cell_facet_corners(Diagonal d, int k) {
  if (d == Diagonal::rising) {
    if (k == 0) return {{{0, 0}, {1, 0}, {1, 1}}};
    return {{{0, 0}, {1, 1}, {0, 1}}};
  }
  if (k == 0) return {{{0, 0}, {1, 0}, {0, 1}}};
  return {{{1, 0}, {1, 1}, {0, 1}}};
}

int cell_facet_at(Diagonal d, double u, double v) {
  if (d == Diagonal::rising) return u >= v ? 0 : 1;
  return u + v <= 1.0 ? 0 : 1;
}

HeightField::HeightField(PatchGeometry geometry, std::vector<double> heights, Diagonal diagonal)
    : HeightField(geometry, std::move(heights),
                  std::vector<Diagonal>(std::size_t(std::clamp(geometry.n_h, 0, 64) * std::clamp(geometry.n_h, 0, 64)),
                                        diagonal)) {}

HeightField::HeightField(PatchGeometry geometry, std::vector<double> heights, std::vector<Diagonal> diagonals)
    : geometry_(geometry), heights_(std::move(heights)), diagonals_(std::move(diagonals)) {
  if (geometry.n_h < 1 || geometry.n_h > 64)
    throw Error("height field: N_h must be 1 to 64, not " + std::to_string(geometry.n_h));
  if (!(geometry.pitch_mm > 0.0) || !std::isfinite(geometry.pitch_mm))
    throw Error("height field: the pitch must be a positive number of millimetres");
  const std::size_t want = std::size_t((geometry.n_h + 1) * (geometry.n_h + 1));
  if (heights_.size() != want)
    throw Error("height field: " + std::to_string(heights_.size()) +
                " heights for N_h = " + std::to_string(geometry.n_h) + ", expected " + std::to_string(want));
  for (double h : heights_)
    if (!std::isfinite(h)) throw Error("height field: heights must be finite");
  if (diagonals_.size() != std::size_t(geometry.n_h * geometry.n_h))
    throw Error("height field: " + std::to_string(diagonals_.size()) + " cell diagonals for N_h = " +
                std::to_string(geometry.n_h) + ", expected " + std::to_string(geometry.n_h * geometry.n_h));
  for (Diagonal d : diagonals_)
    if (d != Diagonal::rising && d != Diagonal::falling) throw Error("height field: a cell diagonal is neither rising nor falling");
}

HeightField HeightField::flat(PatchGeometry geometry, Diagonal diagonal) {
  return {geometry, std::vector<double>(std::size_t((geometry.n_h + 1) * (geometry.n_h + 1)), 0.0), diagonal};
}

HeightField HeightField::with_heights(std::vector<double> heights) const {
  return {geometry_, std::move(heights), diagonals_};
}

double HeightField::max_height() const { return *std::max_element(heights_.begin(), heights_.end()); }
double HeightField::min_height() const { return *std::min_element(heights_.begin(), heights_.end()); }

Ramp HeightField::ramp() const {
  // Within is_periodic's tolerance an edge difference is rounding (a
  // pyramid's closing sum), not a ramp.
  const auto rise = [](double d) { return std::abs(d) <= 1e-12 ? 0.0 : d; };
  return {rise(height(n(), 0) - height(0, 0)), rise(height(0, n()) - height(0, 0))};
}

bool HeightField::is_periodic() const {
  const Ramp r = ramp();
  for (int k = 0; k <= n(); ++k)
    if (std::abs(height(n(), k) - height(0, k) - r.x_mm) > 1e-12 ||
        std::abs(height(k, n()) - height(k, 0) - r.y_mm) > 1e-12)
      return false;
  return true;
}

double HeightField::relief(int i, int j) const {
  const Ramp r = ramp();
  return height(i, j) - (i * r.x_mm + j * r.y_mm) / n();
}

double HeightField::max_relief() const {
  double top = -std::numeric_limits<double>::infinity();
  for (int j = 0; j <= n(); ++j)
    for (int i = 0; i <= n(); ++i) top = std::max(top, relief(i, j));
  return top;
}

double HeightField::min_relief() const {
  double bottom = std::numeric_limits<double>::infinity();
  for (int j = 0; j <= n(); ++j)
    for (int i = 0; i <= n(); ++i) bottom = std::min(bottom, relief(i, j));
  return bottom;
}

std::array<std::array<int, 2>, 3> HeightField::facet_vertex_indices(int facet) const {
  const int cell = facet / 2, i = cell % n(), j = cell / n();
  auto corners = cell_facet_corners(diagonals_[std::size_t(cell)], facet % 2);
  for (auto& c : corners) c = {i + c[0], j + c[1]};
  return corners;
}

std::array<Vec3, 3> HeightField::facet_vertices(int facet) const {
  std::array<Vec3, 3> out;
  const auto idx = facet_vertex_indices(facet);
  for (int k = 0; k < 3; ++k) {
    const auto [a, b] = idx[std::size_t(k)];
    out[std::size_t(k)] = Vec3(a * pitch(), b * pitch(), height(a, b));
  }
  return out;
}

Vec3 HeightField::facet_normal(int facet) const {
  const auto p = facet_vertices(facet);
  return (p[1] - p[0]).cross(p[2] - p[0]).normalized();
}

double HeightField::facet_area(int facet) const {
  const auto p = facet_vertices(facet);
  return 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
}

ShadingFrame facet_frame(const Vec3& n) {
  return ShadingFrame::from_normal_tangent(n, std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY());
}

}  // namespace biscale::mapping
