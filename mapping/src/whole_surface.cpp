#include "biscale/mapping/whole_surface.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <string>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/visibility.hpp"
#include "byte_io.hpp"

namespace biscale::mapping {
namespace {

constexpr std::uint32_t kCheckpointVersion = 1;
constexpr int kSurfaceVersion = 1;

}  // namespace

HeightField Surface::patch_field(int x, int y) const {
  const int n = geometry.n_h;
  std::vector<double> h;
  h.reserve(std::size_t((n + 1) * (n + 1)));
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) h.push_back(height_at(x * n + i, y * n + j));
  return {geometry, std::move(h)};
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
  return {HeightField({side, geometry.pitch_mm}, std::move(window)), k * n, k * n};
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
          const std::size_t v = std::size_t(y * n + j) * std::size_t(s.columns()) + std::size_t(x * n + i);
          sum[v] += f.height(i, j) + offset[Eigen::Index(pixel(x, y))];
          count[v] += 1.0;
        }
    }
  s.heights.resize(sum.size());
  for (std::size_t v = 0; v < sum.size(); ++v) s.heights[v] = double(float(sum[v] / count[v]));
  for (std::size_t p = 0; p < n_pixels; ++p) {
    const Eigen::MatrixXd& w = patches[p].weights;
    for (Eigen::Index f = 0; f < w.rows(); ++f)
      for (Eigen::Index m = 0; m < w.cols(); ++m) s.weights.push_back(w(f, m));
    s.inks.insert(s.inks.end(), mapping.pixels[p].inks.begin(), mapping.pixels[p].inks.end());
  }
  if (s.inks.size() != n_pixels * std::size_t(2 * n * n * channels))
    throw Error("whole-surface mapping: the mapping's pixels do not all have " + std::to_string(channels) +
                " ink channels per facet");
  return s;
}

SurfaceLimitsReport check_limits(const Surface& s, const ManufacturingLimits& limits) {
  SurfaceLimitsReport r;
  const int n = s.geometry.n_h;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const HeightField f = s.patch_field(x, y);
      // Relief above the plane through the corners' mean, tilted by the
      // patch's mean ramps (its edges' mean slopes).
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
      r.widest_relief_mm = std::max(r.widest_relief_mm, hi - lo);
      r.wide_patches += hi - lo > limits.max_height_range_mm + 1e-9 ? 1 : 0;
      for (int facet = 0; facet < f.facet_count(); ++facet) {
        const double slope = std::acos(std::clamp(f.facet_normal(facet).z(), -1.0, 1.0));
        r.steepest_rad = std::max(r.steepest_rad, slope);
        r.steep_facets += slope > limits.max_slope_rad + 1e-9 ? 1 : 0;
      }
    }
  return r;
}

void WholeSurfaceOptions::validate() const {
  if (neighbours < 0 || neighbours > 8)
    throw Error("whole-surface mapping: neighbours must be 0 to 8, not " + std::to_string(neighbours));
  if (error_subdivisions < 1 || error_subdivisions > 64)
    throw Error("whole-surface mapping: error subdivisions must be 1 to 64, not " + std::to_string(error_subdivisions));
  printable.validate();
}

SurfaceErrors refit_boundaries(Surface& s, const Svbrdf& svbrdf, const gamut::Gamut& gamut, const AngularDomain& domain,
                               const WholeSurfaceOptions& options, const SurfaceProgress& progress) {
  options.validate();
  const auto& basis = gamut.data().basis;
  if (s.width != svbrdf.width || s.height != svbrdf.height)
    throw Error("whole-surface mapping: the surface is " + std::to_string(s.width) + " x " + std::to_string(s.height) +
                " pixels, the SVBRDF " + std::to_string(svbrdf.width) + " x " + std::to_string(svbrdf.height));
  if (s.terms != int(basis.size()) || s.channels != int(gamut.data().channels.size()))
    throw Error("whole-surface mapping: the surface's " + std::to_string(s.terms) + " terms and " +
                std::to_string(s.channels) + " ink channels are not the gamut's");
  const int n = s.geometry.n_h, facets = 2 * n * n, terms = s.terms, k = options.neighbours;
  const std::size_t n_pixels = std::size_t(s.width) * std::size_t(s.height);
  const double beyond = s.beyond_print_mm();
  // A facet is on the boundary when one of its vertices is on the patch's edge.
  std::vector<bool> boundary(std::size_t(facets), false);
  {
    const HeightField flat = HeightField::flat(s.geometry);
    for (int f = 0; f < facets; ++f)
      for (const auto& [i, j] : flat.facet_vertex_indices(f))
        if (i == 0 || j == 0 || i == n || j == n) boundary[std::size_t(f)] = true;
  }
  std::vector<Eigen::Index> free_vars, fixed_vars;
  for (int f = 0; f < facets; ++f)
    for (int m = 0; m < terms; ++m) (boundary[std::size_t(f)] ? free_vars : fixed_vars).push_back(f * terms + m);

  SurfaceErrors errors;
  errors.before.resize(n_pixels);
  errors.mapped.resize(n_pixels);
  errors.printed.resize(n_pixels);
  const std::size_t per_weights = std::size_t(facets * terms), per_inks = std::size_t(facets * s.channels);
  std::atomic<std::size_t> done{0};
  std::mutex report;
  const auto tick = [&](std::size_t count) {
    const std::size_t d = done += count;
    if (progress) {
      const std::lock_guard lock(report);
      progress(d, n_pixels);
    }
  };
  const auto refit = [&](std::size_t p) {
    const int x = int(p % std::size_t(s.width)), y = int(p / std::size_t(s.width));
    const Surroundings around = s.surroundings(x, y, k, beyond);
    const HeightField field = s.patch_field(x, y);
    const FacetVisibility visibility(field, around, domain, {options.error_subdivisions});
    const BrdfSamples target = sample_brdf(svbrdf.rotated_brdf_at(x, y), domain);
    const WeightNormalEquations eq = weight_normal_equations(field, visibility, domain, basis, target);
    // (A pixel reads and writes its own weights only.)
    const Eigen::VectorXd before =
        Eigen::Map<const Eigen::VectorXd>(s.weights.data() + p * per_weights, Eigen::Index(per_weights));
    errors.before[p] = weights_error(eq, before);
    // The boundary facets' bounded least squares with the interior fixed:
    // w_b' G_bb w_b - 2 w_b' (r_b - G_bi w_i) + const.
    const Eigen::VectorXd fixed = before(fixed_vars);
    WeightNormalEquations reduced;
    reduced.gram = eq.gram(free_vars, free_vars);
    reduced.rhs = eq.rhs(free_vars) - eq.gram(free_vars, fixed_vars) * fixed;
    reduced.norm2 = eq.norm2 - 2.0 * fixed.dot(eq.rhs(fixed_vars)) + fixed.dot(eq.gram(fixed_vars, fixed_vars) * fixed);
    Eigen::VectorXd after = before;
    after(free_vars) = solve_facet_weights(reduced, terms).weights;
    // Kept only where it helps (the bounded solve stops at a tolerance).
    if (!(weights_error(eq, after) < errors.before[p])) after = before;
    errors.mapped[p] = weights_error(eq, after);
    const PrintableWeights printed = printable_weights(eq, after, gamut, options.printable);
    errors.printed[p] = printed.error;
    std::copy(after.begin(), after.end(), s.weights.begin() + std::ptrdiff_t(p * per_weights));
    for (std::size_t f = 0; f < printed.facets.size(); ++f)
      std::copy(printed.facets[f].ink.begin(), printed.facets[f].ink.end(),
                s.inks.begin() + std::ptrdiff_t(p * per_inks + f * std::size_t(s.channels)));
    tick(1);
  };
  const auto& dir = options.checkpoint_dir;
  if (!dir.empty()) std::filesystem::create_directories(dir);
  const std::size_t block = std::size_t(options.block_pixels);
  for (std::size_t b0 = 0; b0 < n_pixels; b0 += block) {
    const std::size_t b1 = std::min(n_pixels, b0 + block);
    const std::filesystem::path file =
        dir.empty() ? std::filesystem::path() : dir / ("surface-" + std::to_string(b0 / block) + ".bin");
    if (!file.empty() && std::filesystem::exists(file)) {
      detail::ByteReader r(read_text_file(file), file.string());
      if (r.get<std::uint32_t>() != kCheckpointVersion) r.fail("checkpoint version");
      if (r.get<std::uint64_t>() != b0 || r.get<std::uint64_t>() != b1) r.fail("block's pixels");
      for (auto* v : {&errors.before, &errors.mapped, &errors.printed})
        r.get_into(std::span<double>(v->data() + b0, b1 - b0));
      r.get_into(std::span<double>(s.weights.data() + b0 * per_weights, (b1 - b0) * per_weights));
      r.get_into(std::span<std::uint8_t>(s.inks.data() + b0 * per_inks, (b1 - b0) * per_inks));
      r.finish();
      tick(b1 - b0);
    } else {
      tbb::parallel_for(b0, b1, refit);
      if (!file.empty()) {
        detail::ByteWriter w;
        w.put<std::uint32_t>(kCheckpointVersion);
        w.put<std::uint64_t>(b0);
        w.put<std::uint64_t>(b1);
        for (const auto* v : {&errors.before, &errors.mapped, &errors.printed})
          w.put_span(std::span<const double>(v->data() + b0, b1 - b0));
        w.put_span(std::span<const double>(s.weights.data() + b0 * per_weights, (b1 - b0) * per_weights));
        w.put_span(std::span<const std::uint8_t>(s.inks.data() + b0 * per_inks, (b1 - b0) * per_inks));
        write_text_atomically(file, w.bytes());
      }
    }
  }
  return errors;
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
