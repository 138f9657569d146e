#include "biscale/mapping/visibility.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "biscale/core/error.hpp"

namespace biscale::mapping {
namespace {

// Moller-Trumbore on the triangle (a, a + e1, a + e2): the ray parameter of
// the hit, or +infinity.
double intersect(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& e1, const Vec3& e2) {
  const Vec3 pv = d.cross(e2);
  const double det = e1.dot(pv);
  if (std::abs(det) < 1e-300) return std::numeric_limits<double>::infinity();
  const double inv = 1.0 / det;
  const Vec3 tv = o - a;
  const double u = tv.dot(pv) * inv;
  if (u < 0.0 || u > 1.0) return std::numeric_limits<double>::infinity();
  const Vec3 qv = tv.cross(e1);
  const double v = d.dot(qv) * inv;
  if (v < 0.0 || u + v > 1.0) return std::numeric_limits<double>::infinity();
  return e2.dot(qv) * inv;
}

int wrap(int k, int n) { return ((k % n) + n) % n; }

// The directions above the base plane in groups that share an azimuth, each
// from its highest: along one azimuth a height field (a tiling's, ramp
// included, or open surroundings') that hides a point from one elevation
// hides it from every lower one, so a search over a group's elevations
// finds a point's horizon in a few rays.
std::vector<std::vector<std::uint32_t>> azimuth_groups(const DirectionSet& dirs) {
  std::vector<std::uint32_t> order;
  std::vector<Eigen::Vector2d> azimuth(dirs.size(), Eigen::Vector2d::Zero());
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    const Vec3& w = dirs.directions[d];
    if (!(w.z() > 0.0)) continue;  // never visible
    const double r = std::hypot(w.x(), w.y());
    if (r > 0.0) azimuth[d] = Eigen::Vector2d(w.x() / r, w.y() / r);
    order.push_back(std::uint32_t(d));
  }
  const auto angle = [&](std::uint32_t d) { return std::atan2(azimuth[d].y(), azimuth[d].x()); };
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return angle(a) < angle(b); });
  std::vector<std::vector<std::uint32_t>> groups;
  for (std::size_t k = 0; k < order.size(); ++k) {
    // The same azimuth up to the rounding of its direction's components;
    // the zenith (no azimuth) stands alone.
    const bool zenith = azimuth[order[k]].isZero();
    if (k == 0 || zenith || azimuth[order[k - 1]].isZero() ||
        (azimuth[order[k]] - azimuth[order[k - 1]]).lpNorm<Eigen::Infinity>() > 1e-12)
      groups.emplace_back();
    groups.back().push_back(order[k]);
  }
  for (auto& g : groups)
    std::stable_sort(g.begin(), g.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return dirs.directions[a].z() > dirs.directions[b].z(); });
  return groups;
}

// One facet's pairs whose two directions both see some of its sample points,
// with that share (gamma / A_f, gamma as FacetVisibility::gamma). Counting
// the shared points is one popcount per mask word: baseline x86-64 has no
// instruction for it, so the loader picks a build for CPUs with one (the
// counts are the same).
[[gnu::target_clones("popcnt", "default")]] void list_visible_pairs(const std::uint64_t* in, const std::uint64_t* out,
                                                                    std::size_t in_count, std::size_t out_count,
                                                                    std::size_t words, double area, int samples,
                                                                    std::vector<VisiblePair>& list) {
  for (std::size_t o = 0; o < out_count; ++o)
    for (std::size_t i = 0; i < in_count; ++i) {
      int both = 0;
      for (std::size_t w = 0; w < words; ++w) both += std::popcount(in[i * words + w] & out[o * words + w]);
      if (const double g = area * both / samples; g > 0.0)
        list.push_back({std::uint32_t(o * in_count + i), float(g / area)});
    }
}

}  // namespace

RayCaster::RayCaster(const HeightField& field, Boundary boundary)
    : boundary_(boundary), n_(field.n()), pitch_(field.pitch()), size_(field.size_mm()) {
  if (boundary == Boundary::periodic && !field.is_periodic())
    throw Error(
        "visibility: a periodically tiled patch needs equal heights on opposite edges, or edges that differ by one "
        "ramp");
  if (boundary == Boundary::periodic) {
    ramp_ = field.ramp();
    top_ = field.max_relief();
  } else {
    top_ = field.max_height();
  }
  for (int f = 0; f < field.facet_count(); ++f) {
    const auto v = field.facet_vertices(f);
    triangles_.push_back({v, v[1] - v[0], v[2] - v[0]});
  }
  for (int c = 0; c < n_ * n_; ++c) {
    double top = -std::numeric_limits<double>::infinity();
    for (int k = 0; k < 2; ++k)
      for (const Vec3& v : triangles_[std::size_t(2 * c + k)].v) top = std::max(top, v.z());
    cell_top_.push_back(top);
  }
}

bool RayCaster::visible(const Vec3& p, const Vec3& w) const {
  if (w.z() <= 0.0) return false;
  // Heights and the ray are measured from the mean plane (the base plane
  // when the tiling has no ramp): a ray that does not climb it never clears
  // the tiling, and one that does is clear once above the highest relief.
  const double gx = ramp_.x_mm / size_, gy = ramp_.y_mm / size_;
  const double climb = w.z() - gx * w.x() - gy * w.y();
  if (climb <= 0.0) return false;
  const double t_exit = (top_ - (p.z() - gx * p.x() - gy * p.y())) / climb;
  if (t_exit <= 0.0) return true;
  const int n = n_;
  const double pitch = pitch_, t_min = 1e-9 * size_;
  // 2D DDA over the cells the ray's ground track crosses, up to t_exit.
  int ci = int(std::floor(p.x() / pitch)), cj = int(std::floor(p.y() / pitch));
  const int si = w.x() > 0 ? 1 : -1, sj = w.y() > 0 ? 1 : -1;
  const double inf = std::numeric_limits<double>::infinity();
  const double dx = std::abs(w.x()) > 1e-15 ? pitch / std::abs(w.x()) : inf;
  const double dy = std::abs(w.y()) > 1e-15 ? pitch / std::abs(w.y()) : inf;
  double tx = std::abs(w.x()) > 1e-15 ? ((ci + (si > 0)) * pitch - p.x()) / w.x() : inf;
  double ty = std::abs(w.y()) > 1e-15 ? ((cj + (sj > 0)) * pitch - p.y()) / w.y() : inf;
  // The cell (i, j) of the grid's copy (kx, ky) periods away; open, the
  // grid's own copy only.
  int i = wrap(ci, n), j = wrap(cj, n), kx = (ci - i) / n, ky = (cj - j) / n;
  for (double t_cell = 0.0; t_cell <= t_exit;) {
    const bool home = kx == 0 && ky == 0;
    if (boundary_ == Boundary::open && !home) return true;
    // The copy is raised by as many ramps as it is periods away.
    const Vec3 shift(kx * n * pitch, ky * n * pitch, home ? 0.0 : (kx * n * ramp_.x_mm + ky * n * ramp_.y_mm) / n);
    // The ray rises, so it cannot hit a cell it enters above the cell's top.
    if (p.z() + t_cell * w.z() <= cell_top_[std::size_t(j * n + i)] + shift.z()) {
      for (int k = 0; k < 2; ++k) {
        // The grid's own copy (always, when open) uses the cached edges;
        // another is moved vertex by vertex, as the tiling defines it.
        const Triangle& tri = triangles_[std::size_t(2 * (j * n + i) + k)];
        double t;
        if (home) {
          t = intersect(p, w, tri.v[0], tri.e1, tri.e2);
        } else {
          const Vec3 a = tri.v[0] + shift;
          t = intersect(p, w, a, tri.v[1] + shift - a, tri.v[2] + shift - a);
        }
        if (t > t_min && t <= t_exit) return false;
      }
    }
    // The next cell, into the next copy past the grid's edge.
    const auto step = [n](int& cell, int& copy, int s) {
      cell += s;
      if (cell == n || cell < 0) {
        cell -= s * n;
        copy += s;
      }
    };
    if (tx < ty) {
      t_cell = tx;
      tx += dx;
      step(i, kx, si);
    } else {
      t_cell = ty;
      ty += dy;
      step(j, ky, sj);
    }
  }
  return true;
}

FacetVisibility::FacetVisibility(const HeightField& field, const AngularDomain& domain,
                                 const VisibilityOptions& options) {
  compute(field, RayCaster(field, Boundary::periodic), Vec3::Zero(), domain, options);
}

FacetVisibility::FacetVisibility(const HeightField& field, const Surroundings& surroundings,
                                 const AngularDomain& domain, const VisibilityOptions& options) {
  const HeightField& s = surroundings.field;
  const int i0 = surroundings.cell_i, j0 = surroundings.cell_j, n = field.n();
  if (std::abs(s.pitch() - field.pitch()) > 1e-12 * field.pitch())
    throw Error("visibility: the surroundings' pitch differs from the patch's");
  if (i0 < 0 || j0 < 0 || i0 + n > s.n() || j0 + n > s.n())
    throw Error("visibility: the patch (" + std::to_string(n) + " cells at " + std::to_string(i0) + ", " +
                std::to_string(j0) + ") does not fit in its surroundings (" + std::to_string(s.n()) + " cells)");
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      if (std::abs(s.height(i0 + i, j0 + j) - field.height(i, j)) > 1e-12)
        throw Error("visibility: the surroundings' height at the patch's vertex (" + std::to_string(i) + ", " +
                    std::to_string(j) + ") differs from the patch's");
  compute(field, RayCaster(s, Boundary::open), Vec3(i0 * field.pitch(), j0 * field.pitch(), 0.0), domain, options);
}

void VisibilityOptions::validate() const {
  if (subdivisions < 1 || subdivisions > 64)
    throw Error("visibility options: subdivisions must be 1 to 64, not " + std::to_string(subdivisions));
}

void FacetVisibility::compute(const HeightField& field, const RayCaster& caster, const Vec3& offset,
                              const AngularDomain& domain, const VisibilityOptions& options) {
  options.validate();
  const int k = options.subdivisions;
  if (domain.pair_count() > std::numeric_limits<std::uint32_t>::max())
    throw Error("visibility: the domain has too many pairs");
  facets_ = field.facet_count();
  samples_ = k * k;
  in_count_ = domain.incident.size();
  out_count_ = domain.outgoing.size();
  words_ = std::size_t(samples_ + 63) / 64;
  in_.assign(std::size_t(facets_) * in_count_ * words_, 0);
  out_.assign(std::size_t(facets_) * out_count_ * words_, 0);
  area_.resize(std::size_t(facets_));
  pairs_.resize(std::size_t(facets_));
  const bool symmetric = domain.symmetric();
  const auto incident_groups = azimuth_groups(domain.incident),
             outgoing_groups = symmetric ? incident_groups : azimuth_groups(domain.outgoing);
  tbb::parallel_for(0, facets_, [&](int f) {
    const auto v = field.facet_vertices(f);
    const Vec3 n = field.facet_normal(f);
    area_[std::size_t(f)] = field.facet_area(f);
    // Centroids of the k^2 sub-triangles: in barycentric steps of 1/k, the
    // upright ones at (a + 1/3, b + 1/3) and the inverted at (a + 2/3, b + 2/3).
    std::vector<Vec3> points;
    for (int a = 0; a < k; ++a)
      for (int b = 0; a + b < k; ++b) {
        const auto at = [&](double u, double w) { return v[0] + (u / k) * (v[1] - v[0]) + (w / k) * (v[2] - v[0]); };
        points.push_back(at(a + 1.0 / 3, b + 1.0 / 3));
        if (a + b < k - 1) points.push_back(at(a + 2.0 / 3, b + 2.0 / 3));
      }
    const auto fill = [&](const DirectionSet& dirs, const std::vector<std::vector<std::uint32_t>>& groups,
                          std::vector<std::uint64_t>& masks, std::size_t count) {
      const auto mark = [&](std::size_t d, std::size_t s) {
        masks[(std::size_t(f) * count + d) * words_ + s / 64] |= std::uint64_t(1) << (s % 64);
      };
      for (const auto& group : groups) {
        // Those in front of the facet: the group's first `front`, and any
        // that rounding puts in front further down (cast one by one).
        std::size_t front = 0;
        while (front < group.size() && n.dot(dirs.directions[group[front]]) > 0.0) ++front;
        // How many of those the point sees (the relief hides the rest),
        // bracketed first around the previous point's count: neighbouring
        // points mostly share their horizon.
        std::size_t seen = front / 2;
        for (std::size_t s = 0; s < points.size(); ++s) {
          const Vec3 p = points[s] + offset;
          const auto sees = [&](std::size_t k) { return caster.visible(p, dirs.directions[group[k]]); };
          std::size_t lo = 0, hi = front;  // it sees [0, lo) and not [hi, front)
          const auto split = [&](std::size_t k) {
            if (sees(k))
              lo = k + 1;
            else
              hi = k;
          };
          if (seen > 0) split(seen - 1);
          if (lo == seen && seen < hi) split(seen);
          while (lo < hi) split((lo + hi) / 2);
          seen = lo;
          for (std::size_t k = 0; k < seen; ++k) mark(group[k], s);
          for (std::size_t k = front + 1; k < group.size(); ++k)
            if (const Vec3& w = dirs.directions[group[k]]; n.dot(w) > 0.0 && caster.visible(p, w)) mark(group[k], s);
        }
      }
    };
    fill(domain.incident, incident_groups, in_, in_count_);
    if (symmetric)  // the same rays
      std::copy_n(in_mask(f, 0), in_count_ * words_, &out_[std::size_t(f) * out_count_ * words_]);
    else
      fill(domain.outgoing, outgoing_groups, out_, out_count_);
    list_visible_pairs(in_mask(f, 0), out_mask(f, 0), in_count_, out_count_, words_, area_[std::size_t(f)], samples_,
                       pairs_[std::size_t(f)]);
  });
  projected_area_.assign(out_count_, 0.0);
  for (std::size_t o = 0; o < out_count_; ++o)
    for (int f = 0; f < facets_; ++f)
      projected_area_[o] += area_[std::size_t(f)] * fraction_out(f, o) *
                            std::max(0.0, field.facet_normal(f).dot(domain.outgoing.directions[o]));
}

FacetVisibility FacetVisibility::unoccluded(const HeightField& field, const AngularDomain& domain) {
  if (domain.pair_count() > std::numeric_limits<std::uint32_t>::max())
    throw Error("visibility: the domain has too many pairs");
  FacetVisibility v;
  v.facets_ = field.facet_count();
  v.samples_ = 1;
  v.in_count_ = domain.incident.size();
  v.out_count_ = domain.outgoing.size();
  v.words_ = 1;
  v.in_.assign(std::size_t(v.facets_) * v.in_count_, 1);
  v.out_.assign(std::size_t(v.facets_) * v.out_count_, 1);
  std::vector<VisiblePair> all(domain.pair_count());
  for (std::size_t p = 0; p < all.size(); ++p) all[p] = {std::uint32_t(p), 1.0f};
  v.pairs_.assign(std::size_t(v.facets_), all);
  v.projected_area_.assign(v.out_count_, 0.0);
  for (int f = 0; f < v.facets_; ++f) {
    v.area_.push_back(field.facet_area(f));
    for (std::size_t o = 0; o < v.out_count_; ++o)
      v.projected_area_[o] += v.area_.back() * std::max(0.0, field.facet_normal(f).dot(domain.outgoing.directions[o]));
  }
  return v;
}

double FacetVisibility::gamma(int facet, std::size_t i, std::size_t o) const {
  const std::uint64_t *a = in_mask(facet, i), *b = out_mask(facet, o);
  int both = 0;
  for (std::size_t w = 0; w < words_; ++w) both += std::popcount(a[w] & b[w]);
  return area_[std::size_t(facet)] * both / samples_;
}

double FacetVisibility::fraction_in(int facet, std::size_t i) const {
  int c = 0;
  for (const std::uint64_t* w = in_mask(facet, i); w != in_mask(facet, i) + words_; ++w) c += std::popcount(*w);
  return double(c) / samples_;
}

double FacetVisibility::fraction_out(int facet, std::size_t o) const {
  int c = 0;
  for (const std::uint64_t* w = out_mask(facet, o); w != out_mask(facet, o) + words_; ++w) c += std::popcount(*w);
  return double(c) / samples_;
}

}  // namespace biscale::mapping
