#include "biscale/mapping/shading_frame_mapping.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "alternation.hpp"
#include "biscale/core/error.hpp"

namespace biscale::mapping {
namespace {

using Vec2 = Eigen::Vector2d;

// The rotated patch's facets, and which of them lies at a point of the base
// plane: the topmost facet whose projection holds it, else the facet whose
// projection comes nearest (the paper's rule for points outside the patch),
// whose relief above the frame's plane the point then takes, so that a flat
// patch resamples onto its plane. Also each cell's diagonal, rotated and
// projected on the base plane.
class RotatedFacets {
 public:
  RotatedFacets(const HeightField& field, const Mat3& rotation, const Vec2& plane_gradient)
      : gradient_(plane_gradient) {
    const int n = field.n();
    double mean = 0.0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) mean += field.height(i, j) / (n * n);
    const Vec3 centre(0.5 * field.size_mm(), 0.5 * field.size_mm(), mean);
    for (int f = 0; f < field.facet_count(); ++f) {
      std::array<Vec3, 3> v = field.facet_vertices(f);
      for (Vec3& p : v) p = centre + rotation * (p - centre) - Vec3(0.0, 0.0, mean);
      facets_.push_back(v);
    }
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const bool rising = field.diagonal(i, j) == Diagonal::rising;
        const Vec3 from(i * field.pitch(), (rising ? j : j + 1) * field.pitch(), field.height(i, rising ? j : j + 1));
        const Vec3 to((i + 1) * field.pitch(), (rising ? j + 1 : j) * field.pitch(),
                      field.height(i + 1, rising ? j + 1 : j));
        diagonals_.push_back((rotation * (to - from)).head<2>());
      }
  }

  /// The rotated diagonal of the cell that holds `facet`, on the base plane.
  const Vec2& cell_diagonal(int facet) const { return diagonals_[std::size_t(facet / 2)]; }

  struct Hit {
    int facet = -1;
    double z = 0.0;
  };

  Hit at(const Vec2& q) const {
    Hit top{-1, -std::numeric_limits<double>::infinity()}, nearest;
    double nearest_d2 = std::numeric_limits<double>::infinity();
    for (int f = 0; f < int(facets_.size()); ++f) {
      const auto& v = facets_[std::size_t(f)];
      const Vec2 a = v[0].head<2>(), b = v[1].head<2>(), c = v[2].head<2>();
      const Vec2 closest = closest_point(q, a, b, c);
      const double d2 = (closest - q).squaredNorm();
      const double z = height_at(v, closest);
      if (d2 == 0.0 && z > top.z) top = {f, z};
      if (d2 < nearest_d2) {
        nearest_d2 = d2;
        nearest = {f, z + gradient_.dot(q - closest)};
      }
    }
    return top.facet >= 0 ? top : nearest;
  }

 private:
  // Barycentric interpolation of the facet's height at a point of its projection.
  static double height_at(const std::array<Vec3, 3>& v, const Vec2& q) {
    const Vec2 e1 = (v[1] - v[0]).head<2>(), e2 = (v[2] - v[0]).head<2>(), d = q - v[0].head<2>();
    const double det = e1.x() * e2.y() - e1.y() * e2.x();
    if (std::abs(det) < 1e-300) {  // seen edge-on: the nearest vertex's height
      int k = 0;
      for (int m = 1; m < 3; ++m)
        if ((v[std::size_t(m)].head<2>() - q).squaredNorm() < (v[std::size_t(k)].head<2>() - q).squaredNorm()) k = m;
      return v[std::size_t(k)].z();
    }
    const double s = (d.x() * e2.y() - d.y() * e2.x()) / det, t = (e1.x() * d.y() - e1.y() * d.x()) / det;
    return v[0].z() + s * (v[1].z() - v[0].z()) + t * (v[2].z() - v[0].z());
  }

  static Vec2 closest_on_segment(const Vec2& q, const Vec2& a, const Vec2& b) {
    const Vec2 ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    return a + t * ab;
  }

  // The point of triangle abc (in the plane) nearest q: q itself inside.
  static Vec2 closest_point(const Vec2& q, const Vec2& a, const Vec2& b, const Vec2& c) {
    const auto cross = [](const Vec2& u, const Vec2& w) { return u.x() * w.y() - u.y() * w.x(); };
    const double s0 = cross(b - a, q - a), s1 = cross(c - b, q - b), s2 = cross(a - c, q - c);
    if ((s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0)) {
      if (std::abs(cross(b - a, c - a)) > 0.0) return q;
    }
    Vec2 best = closest_on_segment(q, a, b);
    for (const Vec2& p : {closest_on_segment(q, b, c), closest_on_segment(q, c, a)})
      if ((p - q).squaredNorm() < (best - q).squaredNorm()) best = p;
    return best;
  }

  Vec2 gradient_;
  std::vector<std::array<Vec3, 3>> facets_;
  std::vector<Vec2> diagonals_;
};

}  // namespace

Ramp frame_ramp(const PatchGeometry& geometry, const Vec3& normal) {
  if (!(normal.z() >= 0.01))
    throw Error("shading-frame mapping: the shading normal (" + std::to_string(normal.x()) + ", " +
                std::to_string(normal.y()) + ", " + std::to_string(normal.z()) +
                ") is not above the base plane (its z must be at least 0.01)");
  const double size = geometry.n_h * geometry.pitch_mm;
  return {-normal.x() / normal.z() * size, -normal.y() / normal.z() * size};
}

ShadingFrame least_turned_frame(const Vec3& normal) {
  const Vec3 n = normal.normalized(), axis = Vec3::UnitZ().cross(n);
  if (axis.norm() < 1e-15) return {};
  return ShadingFrame::from_rotation(rotation_about(axis.normalized(), std::atan2(axis.norm(), n.z())));
}

BiscalePatch rotate_patch(const BiscalePatch& patch, const ShadingFrame& frame, const ShadingFrame& from) {
  const HeightField& field = patch.field;
  const int n = field.n();
  if (patch.weights.rows() != field.facet_count())
    throw Error("shading-frame mapping: the patch has weights for " + std::to_string(patch.weights.rows()) +
                " facets, not its " + std::to_string(field.facet_count()));
  const Ramp ramp = frame_ramp(field.geometry(), frame.normal());
  const RotatedFacets rotated(field, frame.local_to_world() * from.local_to_world().transpose(),
                              Vec2(ramp.x_mm, ramp.y_mm) / field.size_mm());
  const double p = field.pitch();
  // Relief above the frame's plane at each vertex, then the mean over the
  // vertices that tiling makes one.
  std::vector<double> sum(std::size_t(n * n), 0.0), count(std::size_t(n * n), 0.0);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double z = rotated.at(Vec2(i * p, j * p)).z;
      const std::size_t u = std::size_t((j % n) * n + i % n);
      sum[u] += z - (i * ramp.x_mm + j * ramp.y_mm) / n;
      count[u] += 1.0;
    }
  std::vector<double> heights;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const std::size_t u = std::size_t((j % n) * n + i % n);
      heights.push_back(sum[u] / count[u] + (i * ramp.x_mm + j * ramp.y_mm) / n);
    }
  // Each cell is split along the diagonal nearer in direction to the rotated
  // diagonal above its centre: a quarter turn then resamples a patch exactly.
  std::vector<Diagonal> diagonals;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const Vec2& d = rotated.cell_diagonal(rotated.at(Vec2((i + 0.5) * p, (j + 0.5) * p)).facet);
      diagonals.push_back(std::abs(d.x() + d.y()) >= std::abs(d.x() - d.y()) ? Diagonal::rising : Diagonal::falling);
    }
  BiscalePatch out{HeightField(field.geometry(), std::move(heights), std::move(diagonals)),
                   Eigen::MatrixXd(patch.weights.rows(), patch.weights.cols())};
  for (int f = 0; f < out.field.facet_count(); ++f) {
    Vec2 centroid = Vec2::Zero();
    for (const auto& [a, b] : out.field.facet_vertex_indices(f)) centroid += Vec2(a * p, b * p) / 3.0;
    out.weights.row(f) = patch.weights.row(rotated.at(centroid).facet);
  }
  return out;
}

BrdfMappingOptions turned_start_options(const BrdfMappingOptions& options) {
  BrdfMappingOptions o = options;
  o.patience = options.frame_patience;
  o.max_rounds = options.frame_rounds;
  o.diagonal_passes = options.frame_diagonal_passes;
  return o;
}

BrdfMappingResult detail::alternate_turned(const BiscalePatch& turned, double unrotated_error,
                                           const MappingTarget& target, std::span<const CookTorrance> basis,
                                           const BrdfMappingOptions& options, const MappingDomains& domains,
                                           TurnedStarts resume,
                                           const std::function<void(const TurnedStarts&)>& after_each) {
  options.validate();
  if (!(unrotated_error >= 0.0))
    throw Error("shading-frame mapping: the unrotated patch's error must be 0 or more, not " +
                std::to_string(unrotated_error));
  if (resume.done < 0 || resume.done > options.frame_starts)
    throw Error("shading-frame mapping: a turned start resumed after " + std::to_string(resume.done) +
                " alternations, but it runs at most frame_starts = " + std::to_string(options.frame_starts));
  BrdfMappingOptions o = turned_start_options(options);
  TurnedStarts s = std::move(resume);
  while (s.done < options.frame_starts &&
         (s.done == 0 || s.best.fit_error > options.frame_restart_ratio * unrotated_error)) {
    const int k = s.done;
    o.seed = options.seed + std::uint64_t(k);
    // Progress runs over every alternation the restarts may take.
    if (options.on_round)
      o.on_round = [&, k](int round, int) {
        options.on_round(k * options.frame_rounds + round, options.frame_starts * options.frame_rounds);
      };
    BrdfMappingResult r = alternate(turned, target, basis, o, domains);
    if (k == 0 || r.fit_error < s.best.fit_error) s.best = std::move(r);
    s.done = k + 1;
    s.best.starts = s.done;
    if (after_each) after_each(s);
  }
  return std::move(s.best);
}

BrdfMappingResult map_shading_frame(const BiscalePatch& unrotated, double unrotated_error, const ShadingFrame& frame,
                                    const MappingTarget& rotated_target, std::span<const CookTorrance> basis,
                                    const BrdfMappingOptions& options, const MappingDomains& domains) {
  BrdfMappingResult result = detail::alternate_turned(rotate_patch(unrotated, frame), unrotated_error, rotated_target,
                                                      basis, options, domains);
  result.error = patch_error(result.patch, basis, rotated_target.error, domains.error, options.error_subdivisions);
  return result;
}

}  // namespace biscale::mapping
