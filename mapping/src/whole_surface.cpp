#include "biscale/mapping/whole_surface.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <random>
#include <string>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/visibility.hpp"
#include "byte_io.hpp"
#include "checkpoint_timer.hpp"
#include "height_step.hpp"

namespace biscale::mapping {
namespace {

constexpr std::uint32_t kCheckpointVersion = 1;
constexpr int kSurfaceVersion = 1;

}  // namespace

namespace {

// Every pixel's cells' diagonals laid out as Surface::diagonals.
template <typename PatchOf>
std::vector<Diagonal> surface_diagonals(int width, int height, int n, const PatchOf& patch_of) {
  const std::size_t cells_x = std::size_t(width) * std::size_t(n);
  std::vector<Diagonal> d(cells_x * std::size_t(height) * std::size_t(n));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const HeightField& f = patch_of(std::size_t(y) * std::size_t(width) + std::size_t(x));
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          d[std::size_t(y * n + j) * cells_x + std::size_t(x * n + i)] = f.diagonal(i, j);
    }
  return d;
}

}  // namespace

void Surface::validate() const {
  const auto expect = [](const char* what, std::size_t have, std::size_t want) {
    if (have != want)
      throw Error(std::string("surface: ") + std::to_string(have) + " " + what + ", not the grid's " +
                  std::to_string(want));
  };
  if (width < 1 || height < 1) throw Error("surface: it has no pixels");
  HeightField::flat(geometry);  // checks N_h and the pitch
  const std::size_t pixels = std::size_t(width) * std::size_t(height), facets = std::size_t(geometry.facet_count());
  expect("heights", heights.size(), std::size_t(columns()) * std::size_t(rows()));
  expect("cell diagonals", diagonals.size(), std::size_t(columns() - 1) * std::size_t(rows() - 1));
  expect("facet weights", weights.size(), pixels * facets * std::size_t(std::max(terms, 0)));
  expect("facet inks", inks.size(), pixels * facets * std::size_t(std::max(channels, 0)));
}

HeightField Surface::patch_field(int x, int y) const {
  const int n = geometry.n_h;
  std::vector<double> h;
  h.reserve(std::size_t((n + 1) * (n + 1)));
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) h.push_back(height_at(x * n + i, y * n + j));
  std::vector<Diagonal> d;
  d.reserve(std::size_t(n * n));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) d.push_back(diagonal_at(x * n + i, y * n + j));
  return {geometry, std::move(h), std::move(d)};
}

double Surface::beyond_print_mm() const { return *std::min_element(heights.begin(), heights.end()) - 1.0; }

Surroundings Surface::surroundings(int x, int y, int neighbours, double beyond_mm) const {
  const int n = geometry.n_h, k = neighbours, side = (2 * k + 1) * n;
  std::vector<double> window;
  window.reserve(std::size_t((side + 1) * (side + 1)));
  for (int j = 0; j <= side; ++j)
    for (int i = 0; i <= side; ++i) {
      const int gi = (x - k) * n + i, gj = (y - k) * n + j;
      window.push_back(gi >= 0 && gj >= 0 && gi < columns() && gj < rows() ? height_at(gi, gj) : beyond_mm);
    }
  // Cells beyond the print lie below it all; their diagonal does not matter.
  std::vector<Diagonal> cells;
  cells.reserve(std::size_t(side * side));
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      const int gi = (x - k) * n + i, gj = (y - k) * n + j;
      cells.push_back(gi >= 0 && gj >= 0 && gi + 1 < columns() && gj + 1 < rows() ? diagonal_at(gi, gj)
                                                                                  : Diagonal::rising);
    }
  return {HeightField({side, geometry.pitch_mm}, std::move(window), std::move(cells)), k * n, k * n};
}

Surface tile_patches(const SvbrdfMappingResult& mapping, int width, int height, int channels) {
  const std::size_t n_pixels = std::size_t(width) * std::size_t(height);
  if (width < 1 || height < 1 || mapping.pixels.size() != n_pixels)
    throw Error("whole-surface mapping: the mapping holds " + std::to_string(mapping.pixels.size()) + " pixels, not " +
                std::to_string(width) + " x " + std::to_string(height));
  std::vector<BiscalePatch> patches;
  patches.reserve(n_pixels);
  for (std::size_t p = 0; p < n_pixels; ++p) patches.push_back(pixel_patch(mapping, p));
  Surface s;
  s.width = width;
  s.height = height;
  s.geometry = patches.front().field.geometry();
  s.terms = int(patches.front().weights.cols());
  s.channels = channels;
  const int n = s.geometry.n_h;
  const auto pixel = [&](int x, int y) { return std::size_t(y) * std::size_t(width) + std::size_t(x); };

  // The offsets: least squares over the mean mismatch of each shared edge,
  // offset of pixel 0 held at 0 (the heights' common level is free).
  const auto edge_gap = [&](int x, int y, bool along_x) {  // h(neighbour's near edge) - h(own far edge)
    const HeightField &a = patches[pixel(x, y)].field, &b = patches[along_x ? pixel(x + 1, y) : pixel(x, y + 1)].field;
    double gap = 0.0;
    for (int k = 0; k <= n; ++k) gap += along_x ? b.height(0, k) - a.height(n, k) : b.height(k, 0) - a.height(k, n);
    return gap / (n + 1);
  };
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(Eigen::Index(n_pixels));
  const auto couple = [&](std::size_t a, std::size_t b, double gap) {  // (o_a - o_b - gap)^2
    entries.emplace_back(Eigen::Index(a), Eigen::Index(a), 1.0);
    entries.emplace_back(Eigen::Index(b), Eigen::Index(b), 1.0);
    entries.emplace_back(Eigen::Index(a), Eigen::Index(b), -1.0);
    entries.emplace_back(Eigen::Index(b), Eigen::Index(a), -1.0);
    rhs[Eigen::Index(a)] += gap;
    rhs[Eigen::Index(b)] -= gap;
  };
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      // o_b + h_b(near) should equal o_a + h_a(far): o_b - o_a = -gap.
      if (x + 1 < width) couple(pixel(x + 1, y), pixel(x, y), -edge_gap(x, y, true));
      if (y + 1 < height) couple(pixel(x, y + 1), pixel(x, y), -edge_gap(x, y, false));
    }
  entries.emplace_back(0, 0, 1.0);  // the gauge: a unit pull of pixel 0 towards 0
  const auto size = Eigen::Index(n_pixels);
  Eigen::SparseMatrix<double> laplacian(size, size);
  laplacian.setFromTriplets(entries.begin(), entries.end());
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(laplacian);
  if (solver.info() != Eigen::Success) throw Error("whole-surface mapping: the offsets' system did not factor");
  Eigen::VectorXd offset = solver.solve(rhs);
  offset.array() -= offset[0];

  // Every vertex the mean of the patches that hold it.
  std::vector<double> sum(std::size_t(s.columns()) * std::size_t(s.rows()), 0.0), count(sum.size(), 0.0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const HeightField& f = patches[pixel(x, y)].field;
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
          const std::size_t v = s.vertex_index(x * n + i, y * n + j);
          sum[v] += f.height(i, j) + offset[Eigen::Index(pixel(x, y))];
          count[v] += 1.0;
        }
    }
  s.heights.resize(sum.size());
  for (std::size_t v = 0; v < sum.size(); ++v) s.heights[v] = double(float(sum[v] / count[v]));
  s.diagonals = surface_diagonals(width, height, n, [&](std::size_t p) -> const HeightField& { return patches[p].field; });
  for (std::size_t p = 0; p < n_pixels; ++p) {
    const Eigen::MatrixXd& w = patches[p].weights;
    for (Eigen::Index f = 0; f < w.rows(); ++f)
      for (Eigen::Index m = 0; m < w.cols(); ++m) s.weights.push_back(w(f, m));
    s.inks.insert(s.inks.end(), mapping.pixels[p].inks.begin(), mapping.pixels[p].inks.end());
  }
  if (s.inks.size() != n_pixels * std::size_t(s.geometry.facet_count() * channels))
    throw Error("whole-surface mapping: the mapping's pixels do not all have " + std::to_string(channels) +
                " ink channels per facet");
  return s;
}

namespace {

// A patch's steepest facet and its relief's range: its heights above the
// plane that its edges' mean slopes tilt.
struct PatchLimits {
  double steepest_rad = 0.0, relief_mm = 0.0;
};

PatchLimits patch_limits(const HeightField& f) {
  const int n = f.n();
  double rx = 0.0, ry = 0.0;
  for (int k = 0; k <= n; ++k) {
    rx += (f.height(n, k) - f.height(0, k)) / (n + 1);
    ry += (f.height(k, n) - f.height(k, 0)) / (n + 1);
  }
  double lo = 1e300, hi = -1e300;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double relief = f.height(i, j) - (i * rx + j * ry) / n;
      lo = std::min(lo, relief);
      hi = std::max(hi, relief);
    }
  PatchLimits l{0.0, hi - lo};
  for (int facet = 0; facet < f.facet_count(); ++facet)
    l.steepest_rad = std::max(l.steepest_rad, std::acos(std::clamp(f.facet_normal(facet).z(), -1.0, 1.0)));
  return l;
}

}  // namespace

SurfaceLimitsReport check_limits(const Surface& s, const ManufacturingLimits& limits) {
  s.validate();
  SurfaceLimitsReport r;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const HeightField f = s.patch_field(x, y);
      const PatchLimits l = patch_limits(f);
      r.widest_relief_mm = std::max(r.widest_relief_mm, l.relief_mm);
      r.wide_patches += l.relief_mm > limits.max_height_range_mm + 1e-9 ? 1 : 0;
      for (int facet = 0; facet < f.facet_count(); ++facet) {
        const double slope = std::acos(std::clamp(f.facet_normal(facet).z(), -1.0, 1.0));
        r.steep_facets += slope > limits.max_slope_rad + 1e-9 ? 1 : 0;
      }
      r.steepest_rad = std::max(r.steepest_rad, l.steepest_rad);
    }
  return r;
}

void WholeSurfaceOptions::validate() const {
  if (neighbours < 0 || neighbours > 8)
    throw Error("whole-surface mapping: neighbours must be 0 to 8, not " + std::to_string(neighbours));
  if (max_sweeps < 0 || max_sweeps > 100)
    throw Error("whole-surface mapping: sweeps must be 0 to 100, not " + std::to_string(max_sweeps));
  if (!(sweep_threshold >= 0.0 && sweep_threshold < 1.0))
    throw Error("whole-surface mapping: the sweep threshold must be at least 0 and below 1, not " +
                number_text(sweep_threshold));
  if (block_pixels < 1) throw Error("whole-surface mapping: blocks must hold at least one pixel");
  if (!(checkpoint_seconds >= 0.0))
    throw Error("whole-surface mapping: the seconds between checkpoints must be 0 or more, not " +
                number_text(checkpoint_seconds));
  brdf.validate();
  printable.validate();
}

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// What every pass over a surface shares: the basis, the boundary facets'
// variables, the sweeps' directions (drawn once from the seed), the progress
// report.
class SurfaceMapping {
 public:
  SurfaceMapping(Surface& s, const Svbrdf& svbrdf, const gamut::Gamut& gamut, const AngularDomain& domain,
                 const WholeSurfaceOptions& options, const SurfaceProgress& progress)
      : s_(s),
        svbrdf_(svbrdf),
        gamut_(gamut),
        basis_(gamut.data().basis),
        domain_(domain),
        options_(options),
        progress_(progress),
        n_pixels_(std::size_t(s.width) * std::size_t(s.height)),
        per_weights_(std::size_t(s.geometry.facet_count() * s.terms)),
        per_inks_(std::size_t(s.geometry.facet_count() * s.channels)) {
    // A facet is on the boundary when one of its vertices is on the patch's
    // edge: the facets of the edge's cells, whichever their diagonals (a facet
    // misses one corner of its cell only).
    const int n = s.geometry.n_h;
    for (int f = 0; f < s.geometry.facet_count(); ++f) {
      const int i = f / 2 % n, j = f / 2 / n;
      const bool boundary = i == 0 || j == 0 || i == n - 1 || j == n - 1;
      for (int m = 0; m < s.terms; ++m) (boundary ? free_vars_ : fixed_vars_).push_back(f * s.terms + m);
    }
    std::mt19937_64 rng(options.brdf.seed);
    step_ = detail::draw_step_directions(options.brdf.error_grid, domain, options.brdf.step_phi, rng).domain;
  }

  SurfaceErrors run();

 private:
  // One pixel on the sweeps' directions, with the surface's current heights:
  // its visibility, target, equations, and weights with the boundary refit.
  struct PixelFit {
    HeightField field = HeightField::flat({});
    std::unique_ptr<FacetVisibility> vis;
    BrdfSamples target;
    Eigen::MatrixXd weights;  // facets x terms
    double error = 0.0;
  };

  std::size_t pixel(int x, int y) const { return std::size_t(y) * std::size_t(s_.width) + std::size_t(x); }
  Eigen::VectorXd stored_weights(std::size_t p) const {
    return Eigen::Map<const Eigen::VectorXd>(s_.weights.data() + p * per_weights_, Eigen::Index(per_weights_));
  }
  // The boundary facets' bounded least squares with the interior's weights
  // `start` fixed: w_b' G_bb w_b - 2 w_b' (r_b - G_bi w_i) + const; kept
  // only where it helps (the bounded solve stops at a tolerance).
  Eigen::VectorXd refit_boundary(const WeightNormalEquations& eq, const Eigen::VectorXd& start) const;
  PixelFit fit_pixel(int x, int y, double beyond) const;
  // Pixel p on the whole error grid: its patch, its visibility among its
  // real neighbours with the error's points, its rotated BRDF sampled.
  struct ErrorGridPixel {
    HeightField field;
    FacetVisibility vis;
    BrdfSamples target;
  };
  ErrorGridPixel on_error_grid(std::size_t p, double beyond) const;

  void tiled_pass(SurfaceErrors& errors);
  void sweeps(SurfaceErrors& errors);
  double measure(int sweep, double beyond);
  // One 2 x 2 block's move (origin pixel (bx, by)); writes only its cross.
  void sweep_block(int bx, int by, double beyond);
  void refit_pass(SurfaceErrors& errors);
  // Runs `compute(p)` for every pixel, in parallel, in blocks of
  // block_pixels; each block is kept as `name`-K.bin by `save`, whole when
  // finished and its finished pixels every checkpoint_seconds before, and
  // what is found there is read by `load` instead.
  void per_pixel(const std::string& name, SurfacePhase phase, const std::function<void(std::size_t)>& compute,
                 const std::function<void(std::size_t, std::size_t, detail::ByteWriter&)>& save,
                 const std::function<void(std::size_t, std::size_t, detail::ByteReader&)>& load);
  void report(SurfacePhase phase, int sweep, std::size_t done, std::size_t total) const {
    if (!progress_) return;
    const std::lock_guard lock(report_);
    progress_(phase, sweep, done, total);
  }

  Surface& s_;
  const Svbrdf& svbrdf_;
  const gamut::Gamut& gamut_;
  std::span<const CookTorrance> basis_;
  const AngularDomain& domain_;
  const WholeSurfaceOptions& options_;
  const SurfaceProgress& progress_;
  std::size_t n_pixels_, per_weights_, per_inks_;
  std::vector<Eigen::Index> free_vars_, fixed_vars_;
  AngularDomain step_;
  mutable std::mutex report_;
};

Eigen::VectorXd SurfaceMapping::refit_boundary(const WeightNormalEquations& eq, const Eigen::VectorXd& start) const {
  const Eigen::VectorXd fixed = start(fixed_vars_);
  WeightNormalEquations reduced;
  reduced.gram = eq.gram(free_vars_, free_vars_);
  reduced.rhs = eq.rhs(free_vars_) - eq.gram(free_vars_, fixed_vars_) * fixed;
  reduced.norm2 =
      eq.norm2 - 2.0 * fixed.dot(eq.rhs(fixed_vars_)) + fixed.dot(eq.gram(fixed_vars_, fixed_vars_) * fixed);
  IterativeWeightsOptions iterative;
  iterative.tolerance = options_.brdf.weights_tolerance;
  iterative.start = start(free_vars_);
  Eigen::VectorXd after = start;
  after(free_vars_) = solve_facet_weights(reduced, s_.terms, iterative).weights;
  return weights_error(eq, after) < weights_error(eq, start) ? after : start;
}

SurfaceMapping::PixelFit SurfaceMapping::fit_pixel(int x, int y, double beyond) const {
  PixelFit fit;
  fit.field = s_.patch_field(x, y);
  fit.vis = std::make_unique<FacetVisibility>(fit.field, s_.surroundings(x, y, options_.neighbours, beyond), step_,
                                              VisibilityOptions{options_.brdf.fit_subdivisions});
  fit.target = sample_brdf(svbrdf_.rotated_brdf_at(x, y), step_);
  const WeightNormalEquations eq = weight_normal_equations(fit.field, *fit.vis, step_, basis_, fit.target);
  const Eigen::VectorXd w = refit_boundary(eq, stored_weights(pixel(x, y)));
  fit.error = weights_error(eq, w);
  fit.weights = Eigen::Map<const RowMatrix>(w.data(), s_.geometry.facet_count(), s_.terms);
  return fit;
}

SurfaceMapping::ErrorGridPixel SurfaceMapping::on_error_grid(std::size_t p, double beyond) const {
  const int x = int(p % std::size_t(s_.width)), y = int(p / std::size_t(s_.width));
  HeightField field = s_.patch_field(x, y);
  FacetVisibility vis(field, s_.surroundings(x, y, options_.neighbours, beyond), domain_,
                      {options_.brdf.error_subdivisions});
  return {std::move(field), std::move(vis), sample_brdf(svbrdf_.rotated_brdf_at(x, y), domain_)};
}

// The height step of BRDF mapping summed over a block's four patches, as a
// function of the block's cross heights: each patch its own visibility,
// target and weights, held.
class CrossHeightStep final : public ceres::FirstOrderFunction {
 public:
  struct Patch {
    const HeightField* field;
    std::unique_ptr<detail::HeightStep> step;
    std::vector<std::pair<int, std::size_t>> free;  // (variable, the patch's vertex index)
  };
  CrossHeightStep(std::vector<Patch> patches, int variables) : patches_(std::move(patches)), variables_(variables) {}
  int NumParameters() const override { return variables_; }
  bool Evaluate(const double* x, double* cost, double* gradient) const override {
    *cost = 0.0;
    if (gradient) std::fill(gradient, gradient + variables_, 0.0);
    for (const Patch& p : patches_) {
      std::vector<double> h = p.field->heights();
      for (const auto& [v, k] : p.free) h[k] = x[v];
      const HeightField field = p.field->with_heights(std::move(h));
      if (!gradient) {
        *cost += p.step->evaluate(field);
        continue;
      }
      std::vector<double> d(field.heights().size(), 0.0);
      *cost += p.step->evaluate(field, d);
      for (const auto& [v, k] : p.free) gradient[v] += d[k];
    }
    return true;
  }

 private:
  std::vector<Patch> patches_;
  int variables_;
};

void SurfaceMapping::sweep_block(int bx, int by, double beyond) {
  const int n = s_.geometry.n_h;
  // The cross: column (bx + 1) n and row (by + 1) n inside the block, its ends excluded.
  std::vector<std::size_t> cross;
  for (int j = by * n + 1; j < (by + 2) * n; ++j) cross.push_back(s_.vertex_index((bx + 1) * n, j));
  for (int i = bx * n + 1; i < (bx + 2) * n; ++i)
    if (i != (bx + 1) * n) cross.push_back(s_.vertex_index(i, (by + 1) * n));
  std::vector<double> start(cross.size());
  for (std::size_t v = 0; v < cross.size(); ++v) start[v] = s_.heights[cross[v]];

  std::array<PixelFit, 4> fits;
  std::array<PatchLimits, 4> start_limits;
  double start_error = 0.0;
  std::vector<CrossHeightStep::Patch> patches;
  for (int q = 0; q < 4; ++q) {
    const int x = bx + q % 2, y = by + q / 2;
    fits[std::size_t(q)] = fit_pixel(x, y, beyond);
    PixelFit& fit = fits[std::size_t(q)];
    start_error += fit.error;
    start_limits[std::size_t(q)] = patch_limits(fit.field);
    CrossHeightStep::Patch patch{&fit.field,
                                 std::make_unique<detail::HeightStep>(fit.field, Ramp{}, options_.brdf.limits,
                                                                      *fit.vis, step_, basis_, fit.weights, fit.target),
                                 {}};
    std::vector<std::size_t> moving;
    for (int v = 0; v < int(cross.size()); ++v) {
      const int i = int(cross[std::size_t(v)] % std::size_t(s_.columns())) - x * n,
                j = int(cross[std::size_t(v)] / std::size_t(s_.columns())) - y * n;
      if (i < 0 || j < 0 || i > n || j > n) continue;
      patch.free.emplace_back(v, std::size_t(j * (n + 1) + i));
      moving.push_back(patch.free.back().second);
    }
    // Facets away from the cross keep their terms through the step.
    patch.step->hold_facets(fit.field, moving);
    patches.push_back(std::move(patch));
  }
  std::vector<double> x = start;
  detail::minimize_heights(new CrossHeightStep(std::move(patches), int(cross.size())), x,
                           options_.brdf.height_iterations);

  // The move, written into the cross (no other block of this class reads it),
  // kept when it helps with the visibility recomputed, else halved.
  const auto set = [&](const std::vector<double>& h) {
    for (std::size_t v = 0; v < cross.size(); ++v) s_.heights[cross[v]] = double(float(h[v]));
  };
  const ManufacturingLimits& limits = options_.brdf.limits;
  for (int attempt = 0; attempt < 3; ++attempt) {
    set(x);
    double error = 0.0;
    bool within = *std::min_element(x.begin(), x.end()) > beyond;
    for (int q = 0; q < 4 && within; ++q) {
      const int px = bx + q % 2, py = by + q / 2;
      const HeightField field = s_.patch_field(px, py);
      const PatchLimits l = patch_limits(field), was = start_limits[std::size_t(q)];
      within = l.steepest_rad <= std::max(limits.max_slope_rad, was.steepest_rad) + 1e-12 &&
               l.relief_mm <= std::max(limits.max_height_range_mm, was.relief_mm) + 1e-12;
      if (!within) break;
      const PixelFit& fit = fits[std::size_t(q)];
      const FacetVisibility vis(field, s_.surroundings(px, py, options_.neighbours, beyond), step_,
                                {options_.brdf.fit_subdivisions});
      error += relative_brdf_error(fit.target, effective_brdf(field, vis, step_, basis_, fit.weights), step_);
    }
    if (within && error < start_error) return;
    for (std::size_t v = 0; v < x.size(); ++v) x[v] = 0.5 * (x[v] + start[v]);
  }
  set(start);
}

double SurfaceMapping::measure(int sweep, double beyond) {
  std::vector<double> e(n_pixels_);
  std::atomic<std::size_t> done{0};
  tbb::parallel_for(std::size_t(0), n_pixels_, [&](std::size_t p) {
    e[p] = fit_pixel(int(p % std::size_t(s_.width)), int(p / std::size_t(s_.width)), beyond).error;
    report(SurfacePhase::measure, sweep, ++done, n_pixels_);
  });
  double mean = 0.0;
  for (double v : e) mean += v;  // in pixel order, whatever the threads
  return mean / double(n_pixels_);
}

// The sweeps' state, saved at the end of each class and within it every
// checkpoint_seconds: the sweep, class and block reached, the mean errors so
// far, the heights, and the heights before the sweep.
void SurfaceMapping::sweeps(SurfaceErrors& errors) {
  if (options_.max_sweeps == 0 || s_.width < 2 || s_.height < 2) return;
  const int stride = 2 + options_.neighbours, classes = stride * stride;
  const int bw = s_.width - 1, bh = s_.height - 1;
  // Blocks whose origins are `stride` apart read pixels (neighbours around
  // the block) that no other block of the class writes.
  const auto class_origins = [&](int c) {
    std::vector<std::pair<int, int>> origins;
    for (int by = c / stride; by < bh; by += stride)
      for (int bx = c % stride; bx < bw; bx += stride) origins.emplace_back(bx, by);
    return origins;
  };
  // One level for the vertices beyond the print through all sweeps (the
  // tiled surface's), so that a resumed run casts the same rays; the sweeps
  // keep every height above it.
  const double beyond = s_.beyond_print_mm();
  const std::filesystem::path file =
      options_.checkpoint_dir.empty() ? std::filesystem::path() : options_.checkpoint_dir / "sweeps.bin";
  int sweep = 1, next_class = 0;
  std::size_t next_block = 0;
  std::vector<double> before_sweep = s_.heights;
  if (!file.empty() && std::filesystem::exists(file)) {
    detail::ByteReader r(read_text_file(file), file.string());
    if (r.get<std::uint32_t>() != kCheckpointVersion) r.fail("checkpoint version");
    sweep = int(r.get<std::int32_t>());
    next_class = int(r.get<std::int32_t>());
    next_block = r.get<std::uint64_t>();
    errors.sweeps = r.get_sized_vector<double>(std::size_t(options_.max_sweeps) + 1);
    if (sweep < 1 || sweep > options_.max_sweeps + 1 || next_class < 0 || next_class > classes ||
        (next_class < classes && next_block > class_origins(next_class).size()) || errors.sweeps.empty())
      r.fail("sweep, class and block");
    r.get_into(std::span<double>(s_.heights));
    r.get_into(std::span<double>(before_sweep));
    r.finish();
    if (next_class == classes) return;  // finished
  } else {
    errors.sweeps.push_back(measure(0, beyond));
  }
  // (A finished run is saved with the next class past the last.)
  const auto save = [&](int at_sweep, int at_class, std::size_t at_block) {
    if (file.empty()) return;
    detail::ByteWriter w;
    w.put<std::uint32_t>(kCheckpointVersion);
    w.put<std::int32_t>(at_sweep);
    w.put<std::int32_t>(at_class);
    w.put<std::uint64_t>(at_block);
    w.put_vector(errors.sweeps);
    w.put_span(std::span<const double>(s_.heights));
    w.put_span(std::span<const double>(before_sweep));
    write_text_atomically(file, w.bytes());
  };
  const std::size_t blocks = std::size_t(bw) * std::size_t(bh);
  // The blocks of a class are independent, so how many run between saves
  // changes nothing but what a kill loses.
  detail::CheckpointTimer timer(options_.checkpoint_seconds);
  for (; sweep <= options_.max_sweeps; ++sweep) {
    std::atomic<std::size_t> done{0};
    for (int c = next_class; c < classes; ++c) {
      const std::vector<std::pair<int, int>> origins = class_origins(c);
      for (std::size_t k0 = c == next_class ? next_block : 0; k0 < origins.size(); k0 += timer.chunk()) {
        const std::size_t k1 = std::min(origins.size(), k0 + timer.chunk());
        tbb::parallel_for(k0, k1, [&](std::size_t k) {
          sweep_block(origins[k].first, origins[k].second, beyond);
          report(SurfacePhase::sweep, sweep, ++done, blocks);
        });
        if (k1 == origins.size()) {
          if (c + 1 < classes) save(sweep, c + 1, 0);
        } else if (timer.due()) {
          save(sweep, c, k1);
        } else {
          continue;
        }
        timer.saved();
      }
    }
    next_class = 0;
    next_block = 0;
    const double e = measure(sweep, beyond), last = errors.sweeps.back();
    // A sweep that does not lower the error is undone, and the last.
    if (e < last)
      errors.sweeps.push_back(e);
    else
      s_.heights = before_sweep;
    before_sweep = s_.heights;
    const bool finished = !(last - e >= options_.sweep_threshold) || sweep == options_.max_sweeps;
    save(sweep + 1, finished ? classes : 0, 0);
    if (finished) return;
  }
}

void SurfaceMapping::per_pixel(const std::string& name, SurfacePhase phase,
                               const std::function<void(std::size_t)>& compute,
                               const std::function<void(std::size_t, std::size_t, detail::ByteWriter&)>& save,
                               const std::function<void(std::size_t, std::size_t, detail::ByteReader&)>& load) {
  const auto& dir = options_.checkpoint_dir;
  const std::size_t block = std::size_t(options_.block_pixels);
  std::atomic<std::size_t> done{0};
  detail::CheckpointTimer timer(options_.checkpoint_seconds);
  for (std::size_t b0 = 0; b0 < n_pixels_; b0 += block) {
    const std::size_t b1 = std::min(n_pixels_, b0 + block);
    const std::filesystem::path file =
        dir.empty() ? std::filesystem::path() : dir / (name + "-" + std::to_string(b0 / block) + ".bin");
    // A block's file holds its pixels b0 to `from`: all, or those finished
    // when it was last saved.
    std::size_t from = b0;
    if (!file.empty() && std::filesystem::exists(file)) {
      detail::ByteReader r(read_text_file(file), file.string());
      if (r.get<std::uint32_t>() != kCheckpointVersion) r.fail("checkpoint version");
      from = r.get<std::uint64_t>() == b0 ? std::size_t(r.get<std::uint64_t>()) : 0;
      if (from <= b0 || from > b1) r.fail("block's pixels");
      load(b0, from, r);
      r.finish();
      report(phase, 0, done += from - b0, n_pixels_);
    }
    const auto keep = [&](std::size_t upto) {
      detail::ByteWriter w;
      w.put<std::uint32_t>(kCheckpointVersion);
      w.put<std::uint64_t>(b0);
      w.put<std::uint64_t>(upto);
      save(b0, upto, w);
      write_text_atomically(file, w.bytes());
      timer.saved();
    };
    while (from < b1) {
      const std::size_t to = std::min(b1, from + timer.chunk());
      tbb::parallel_for(from, to, [&](std::size_t p) {
        compute(p);
        report(phase, 0, ++done, n_pixels_);
      });
      from = to;
      if (!file.empty() && (from == b1 || timer.due())) keep(from);
    }
  }
}

void SurfaceMapping::tiled_pass(SurfaceErrors& errors) {
  errors.before.resize(n_pixels_);
  const double beyond = s_.beyond_print_mm();
  per_pixel(
      "tiled", SurfacePhase::tiled,
      [&](std::size_t p) {
        const ErrorGridPixel e = on_error_grid(p, beyond);
        const Eigen::VectorXd w = stored_weights(p);
        errors.before[p] =
            relative_brdf_error(e.target,
                                effective_brdf(e.field, e.vis, domain_, basis_,
                                               Eigen::Map<const RowMatrix>(w.data(), e.vis.facet_count(), s_.terms)),
                                domain_);
      },
      [&](std::size_t b0, std::size_t b1, detail::ByteWriter& w) {
        w.put_span(std::span<const double>(errors.before.data() + b0, b1 - b0));
      },
      [&](std::size_t b0, std::size_t b1, detail::ByteReader& r) {
        r.get_into(std::span<double>(errors.before.data() + b0, b1 - b0));
      });
}

void SurfaceMapping::refit_pass(SurfaceErrors& errors) {
  errors.mapped.resize(n_pixels_);
  errors.printed.resize(n_pixels_);
  const double beyond = s_.beyond_print_mm();
  per_pixel(
      "surface", SurfacePhase::refit,
      [&](std::size_t p) {
        const ErrorGridPixel e = on_error_grid(p, beyond);
        const WeightNormalEquations eq = weight_normal_equations(e.field, e.vis, domain_, basis_, e.target);
        // (A pixel reads and writes its own weights only.)
        const Eigen::VectorXd after = refit_boundary(eq, stored_weights(p));
        errors.mapped[p] = weights_error(eq, after);
        const PrintableWeights printed = printable_weights(eq, after, gamut_, options_.printable);
        errors.printed[p] = printed.error;
        std::copy(after.begin(), after.end(), s_.weights.begin() + std::ptrdiff_t(p * per_weights_));
        for (std::size_t f = 0; f < printed.facets.size(); ++f)
          std::copy(printed.facets[f].ink.begin(), printed.facets[f].ink.end(),
                    s_.inks.begin() + std::ptrdiff_t(p * per_inks_ + f * std::size_t(s_.channels)));
      },
      [&](std::size_t b0, std::size_t b1, detail::ByteWriter& w) {
        for (const auto* v : {&errors.mapped, &errors.printed})
          w.put_span(std::span<const double>(v->data() + b0, b1 - b0));
        w.put_span(std::span<const double>(s_.weights.data() + b0 * per_weights_, (b1 - b0) * per_weights_));
        w.put_span(std::span<const std::uint8_t>(s_.inks.data() + b0 * per_inks_, (b1 - b0) * per_inks_));
      },
      [&](std::size_t b0, std::size_t b1, detail::ByteReader& r) {
        for (auto* v : {&errors.mapped, &errors.printed}) r.get_into(std::span<double>(v->data() + b0, b1 - b0));
        r.get_into(std::span<double>(s_.weights.data() + b0 * per_weights_, (b1 - b0) * per_weights_));
        r.get_into(std::span<std::uint8_t>(s_.inks.data() + b0 * per_inks_, (b1 - b0) * per_inks_));
      });
}

SurfaceErrors SurfaceMapping::run() {
  if (!options_.checkpoint_dir.empty()) std::filesystem::create_directories(options_.checkpoint_dir);
  SurfaceErrors errors;
  tiled_pass(errors);
  sweeps(errors);
  refit_pass(errors);
  return errors;
}

}  // namespace

SurfaceErrors map_whole_surface(Surface& s, const Svbrdf& svbrdf, const gamut::Gamut& gamut,
                                const AngularDomain& domain, const WholeSurfaceOptions& options,
                                const SurfaceProgress& progress) {
  options.validate();
  s.validate();
  const auto& basis = gamut.data().basis;
  if (s.width != svbrdf.width || s.height != svbrdf.height)
    throw Error("whole-surface mapping: the surface is " + std::to_string(s.width) + " x " + std::to_string(s.height) +
                " pixels, the SVBRDF " + std::to_string(svbrdf.width) + " x " + std::to_string(svbrdf.height));
  if (s.terms != int(basis.size()) || s.channels != int(gamut.data().channels.size()))
    throw Error("whole-surface mapping: the surface's " + std::to_string(s.terms) + " terms and " +
                std::to_string(s.channels) + " ink channels are not the gamut's");
  if (s.geometry.n_h != options.brdf.geometry.n_h || s.geometry.pitch_mm != options.brdf.geometry.pitch_mm)
    throw Error("whole-surface mapping: the surface's patches are not the options' geometry (N_h " +
                std::to_string(s.geometry.n_h) + ", not " + std::to_string(options.brdf.geometry.n_h) + ")");
  const auto grid_size = std::size_t(options.brdf.error_grid.size());
  if (domain.incident.size() != grid_size || domain.outgoing.size() != grid_size)
    throw Error("whole-surface mapping: the domain was built for another error grid than the options'");
  return SurfaceMapping(s, svbrdf, gamut, domain, options, progress).run();
}

}  // namespace biscale::mapping

namespace biscale::mapping {

PatchesFile surface_patches(const Surface& s, const SurfaceErrors& errors, const SvbrdfMappingResult& mapping,
                            const SvbrdfMappingOptions& options, std::vector<std::string> channels,
                            nlohmann::json provenance) {
  const std::size_t n_pixels = std::size_t(s.width) * std::size_t(s.height);
  if (mapping.pixels.size() != n_pixels || errors.mapped.size() != n_pixels || errors.printed.size() != n_pixels)
    throw Error("whole-surface mapping: the surface, its errors and its mapping disagree in size");
  PatchesFile f;
  f.width = s.width;
  f.height = s.height;
  f.geometry = s.geometry;
  f.limits = options.brdf.limits;
  f.error_grid = options.brdf.error_grid;
  f.error_subdivisions = options.brdf.error_subdivisions;
  f.channels = std::move(channels);
  f.terms = s.terms;
  f.provenance = std::move(provenance);
  for (std::size_t p = 0; p < n_pixels; ++p) {
    f.patches.push_back(s.patch_field(int(p % std::size_t(s.width)), int(p / std::size_t(s.width))));
    f.patch_of.push_back(std::uint32_t(p));
    f.cluster.push_back(mapping.pixels[p].cluster);
    f.height_rounds.push_back(mapping.pixels[p].height_rounds ? 1 : 0);
  }
  f.mapped_error = errors.mapped;
  f.printed_error = errors.printed;
  f.weights.assign(s.weights.begin(), s.weights.end());
  f.inks = s.inks;
  return f;
}

void write_surface(const std::filesystem::path& dir, const Surface& s, const PatchesFile& patches,
                   const nlohmann::json& summary) {
  s.validate();
  if (patches.width != s.width || patches.height != s.height)
    throw Error("surface file: the patches are not the surface's");
  ImageF heights(s.columns(), s.rows(), 1);
  for (int j = 0; j < s.rows(); ++j)
    for (int i = 0; i < s.columns(); ++i) heights.at(i, j) = float(s.height_at(i, j));
  write_exr(dir / "heights.exr", heights, {"Z"},
            {{"biscale.content", "surface vertex heights in mm, vertex (i, j) at (i, j) times the pitch"}});
  write_patches(dir / "patches.bin", patches);
  const nlohmann::json doc = {
      {"format", "biscale-surface"},
      {"version", kSurfaceVersion},
      {"width", s.width},
      {"height", s.height},
      {"n_h", s.geometry.n_h},
      {"pitch_mm", s.geometry.pitch_mm},
      {"columns", s.columns()},
      {"rows", s.rows()},
      {"size_mm", {(s.columns() - 1) * s.geometry.pitch_mm, (s.rows() - 1) * s.geometry.pitch_mm}},
      {"heights", "heights.exr"},
      {"patches", "patches.bin"},
      {"channels", patches.channels},
      {"terms", s.terms},
      {"limits",
       {{"max_height_range_mm", patches.limits.max_height_range_mm}, {"max_slope_rad", patches.limits.max_slope_rad}}},
      {"summary", summary},
      {"provenance", patches.provenance}};
  json_util::write_file(dir / "surface.json", doc);
}

Surface read_surface(const std::filesystem::path& dir) {
  const std::filesystem::path json_path = dir / "surface.json";
  const std::string where = json_path.string();
  const nlohmann::json doc = json_util::parse_file(json_path);
  json_util::require_format(doc, "biscale-surface", kSurfaceVersion, where);
  const PatchesFile patches = read_patches(dir / "patches.bin");
  const auto expect = [&](const char* field, long long want) {
    if (json_util::get_integer(doc, field, where, 0, 1LL << 40) != want)
      throw Error(where + ": " + field + ": " + std::to_string(want) + " in " + (dir / "patches.bin").string() +
                  ", not " + doc[field].dump());
  };
  expect("width", patches.width);
  expect("height", patches.height);
  expect("n_h", patches.geometry.n_h);
  expect("terms", patches.terms);
  Surface s;
  s.width = patches.width;
  s.height = patches.height;
  s.geometry = patches.geometry;
  s.terms = patches.terms;
  s.channels = int(patches.channels.size());
  expect("columns", s.columns());
  expect("rows", s.rows());
  const ImageF heights = read_exr_float(dir / "heights.exr", {"Z"});
  if (heights.width != s.columns() || heights.height != s.rows())
    throw Error((dir / "heights.exr").string() + ": " + std::to_string(heights.width) + " x " +
                std::to_string(heights.height) + " vertices, not the surface's " + std::to_string(s.columns()) + " x " +
                std::to_string(s.rows()));
  for (float h : heights.data)
    if (!std::isfinite(h)) throw Error((dir / "heights.exr").string() + ": a height is not finite");
  s.heights.assign(heights.data.begin(), heights.data.end());
  const int n = s.geometry.n_h;
  s.diagonals = surface_diagonals(s.width, s.height, n, [&](std::size_t p) -> const HeightField& {
    return patches.patches[patches.patch_of[p]];
  });
  for (std::size_t p = 0; p < patches.pixel_count(); ++p) {
    const int x = int(p % std::size_t(s.width)), y = int(p / std::size_t(s.width));
    const HeightField& f = patches.patches[patches.patch_of[p]];
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i)
        if (f.height(i, j) != s.height_at(x * n + i, y * n + j))
          throw Error((dir / "patches.bin").string() + ": pixel " + std::to_string(x) + "," + std::to_string(y) +
                      ": its patch is not the surface's at vertex (" + std::to_string(i) + ", " + std::to_string(j) +
                      ")");
  }
  s.weights.assign(patches.weights.begin(), patches.weights.end());
  s.inks = patches.inks;
  return s;
}

}  // namespace biscale::mapping
