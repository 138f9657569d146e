#include "biscale/mapping/svbrdf_mapping.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <optional>
#include <span>
#include <string>

#include "alternation.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/check.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/shading_frame_mapping.hpp"
#include "biscale/mapping/shared_weights.hpp"
#include "byte_io.hpp"
#include "checkpoint_timer.hpp"

namespace biscale::mapping {
namespace {

Brdf pixel_brdf(const Svbrdf& s, std::size_t pixel) {
  return s.brdf_at(int(pixel % std::size_t(s.width)), int(pixel / std::size_t(s.width)));
}

// Lobe shapes are compared on this many pixels at once (fixed: the cover
// does not depend on the thread count).
constexpr std::size_t kShapeChunk = 4096;
// Members refit one after the other, each from its predecessor's weights (a
// fixed length: the results do not depend on the thread count).
constexpr std::size_t kChain = 16;
// Shading-frame representatives start from a neighbour's finished patch
// within square tiles of this many pixels a side (fixed by the input, not
// the threads).
constexpr int kFrameTile = 8;

// ---- Checkpoint files: one per representative, one per block of members.
constexpr std::uint32_t kCheckpointVersion = 2;

std::filesystem::path rep_file(const std::filesystem::path& dir, std::size_t c) {
  return dir / ("rep-" + std::to_string(c) + ".bin");
}
std::filesystem::path starts_file(const std::filesystem::path& dir, std::size_t c) {
  return dir / ("rep-" + std::to_string(c) + "-starts.bin");
}
std::filesystem::path block_file(const std::filesystem::path& dir, std::size_t c, std::size_t b) {
  return dir / ("block-" + std::to_string(c) + "-" + std::to_string(b) + ".bin");
}
std::filesystem::path part_file(const std::filesystem::path& dir, std::size_t c, std::size_t b) {
  return dir / ("block-" + std::to_string(c) + "-" + std::to_string(b) + "-heights.bin");
}

void put_patch(detail::ByteWriter& w, const BiscalePatch& patch) {
  w.put<std::int32_t>(patch.field.n());
  w.put<double>(patch.field.pitch());
  w.put_vector(patch.field.heights());
  w.put_span(std::span<const Diagonal>(patch.field.diagonals()));
  w.put<std::int64_t>(patch.weights.rows());
  w.put<std::int64_t>(patch.weights.cols());
  w.put_span(std::span<const double>(patch.weights.data(), std::size_t(patch.weights.size())));
}

BiscalePatch get_patch(detail::ByteReader& r, const BrdfMappingOptions& options, int terms) {
  const int n = r.get<std::int32_t>();
  const double pitch = r.get<double>();
  if (n != options.geometry.n_h || pitch != options.geometry.pitch_mm) r.fail("patch geometry (another run's options)");
  std::vector<double> heights = r.get_vector<double>(std::size_t((n + 1) * (n + 1)));
  HeightField field({n, pitch}, std::move(heights), r.get_diagonals(std::size_t(n * n)));
  const auto rows = r.get<std::int64_t>(), cols = r.get<std::int64_t>();
  if (rows != field.facet_count() || cols != terms) r.fail("weights' shape");
  Eigen::MatrixXd weights(rows, cols);
  r.get_into(std::span<double>(weights.data(), std::size_t(weights.size())));
  return {std::move(field), std::move(weights)};
}

void save_rep(const std::filesystem::path& path, const BiscalePatch& patch) {
  detail::ByteWriter w;
  w.put<std::uint32_t>(kCheckpointVersion);
  put_patch(w, patch);
  write_text_atomically(path, w.bytes());
}

BiscalePatch load_rep(const std::filesystem::path& path, const BrdfMappingOptions& options, int terms) {
  detail::ByteReader r(read_text_file(path), path.string());
  if (r.get<std::uint32_t>() != kCheckpointVersion) r.fail("checkpoint version");
  BiscalePatch patch = get_patch(r, options, terms);
  r.finish();
  return patch;
}

// A turned representative's finished alternations: what the next one needs
// to give the uninterrupted run's result (the best's fit error decides on
// restarts and ties).
void save_starts(const std::filesystem::path& path, const detail::TurnedStarts& s) {
  detail::ByteWriter w;
  w.put<std::uint32_t>(kCheckpointVersion);
  w.put<std::int32_t>(s.done);
  w.put<std::uint64_t>(s.best.seed);
  w.put<double>(s.best.fit_error);
  put_patch(w, s.best.patch);
  write_text_atomically(path, w.bytes());
}

detail::TurnedStarts load_starts(const std::filesystem::path& path, const BrdfMappingOptions& options, int terms) {
  detail::ByteReader r(read_text_file(path), path.string());
  if (r.get<std::uint32_t>() != kCheckpointVersion) r.fail("checkpoint version");
  detail::TurnedStarts s;
  s.done = r.get<std::int32_t>();
  if (s.done < 1 || s.done > options.frame_starts)
    r.fail(std::to_string(s.done) + " alternations done, not 1 to frame_starts (" +
           std::to_string(options.frame_starts) + ")");
  s.best.starts = s.done;
  s.best.seed = r.get<std::uint64_t>();
  s.best.fit_error = r.get<double>();
  if (!(s.best.fit_error >= 0.0)) r.fail("the best alternation's fit error");
  s.best.patch = get_patch(r, options, terms);
  r.finish();
  return s;
}

void put_pixels(detail::ByteWriter& w, std::span<const PixelMapping> pixels) {
  w.put<std::uint64_t>(pixels.size());
  for (const PixelMapping& p : pixels) {
    w.put<std::uint32_t>(p.cluster);
    w.put<std::uint8_t>(p.height_rounds ? 1 : 0);
    w.put_vector(p.own_heights);
    w.put<std::uint64_t>(std::uint64_t(p.weights.size()));
    w.put_span(std::span<const double>(p.weights.data(), std::size_t(p.weights.size())));
    w.put_vector(p.inks);
    w.put<double>(p.mapped_error);
    w.put<double>(p.printed_error);
  }
}

std::vector<PixelMapping> get_pixels(detail::ByteReader& r, std::uint32_t cluster, std::size_t count,
                                     std::size_t weights, std::size_t inks, std::size_t heights) {
  if (r.get<std::uint64_t>() != count) r.fail("pixel count");
  std::vector<PixelMapping> out(count);
  for (PixelMapping& p : out) {
    p.cluster = r.get<std::uint32_t>();
    if (p.cluster != cluster) r.fail("cluster " + std::to_string(p.cluster) + ", not " + std::to_string(cluster));
    p.height_rounds = r.get<std::uint8_t>() != 0;
    p.own_heights = r.get_sized_vector<double>(heights);
    if (!p.own_heights.empty() && p.own_heights.size() != heights) r.fail("own heights");
    if (r.get<std::uint64_t>() != weights) r.fail("weight count");
    p.weights.resize(Eigen::Index(weights));
    r.get_into(std::span<double>(p.weights.data(), weights));
    p.inks = r.get_sized_vector<std::uint8_t>(inks);
    if (p.inks.size() != inks) r.fail("ink count");
    p.mapped_error = r.get<double>();
    p.printed_error = r.get<double>();
  }
  return out;
}

void save_block(const std::filesystem::path& path, std::span<const PixelMapping> pixels) {
  detail::ByteWriter w;
  w.put<std::uint32_t>(kCheckpointVersion);
  put_pixels(w, pixels);
  write_text_atomically(path, w.bytes());
}

std::vector<PixelMapping> load_block(const std::filesystem::path& path, std::uint32_t cluster, std::size_t count,
                                     std::size_t weights, std::size_t inks, std::size_t heights) {
  detail::ByteReader r(read_text_file(path), path.string());
  if (r.get<std::uint32_t>() != kCheckpointVersion) r.fail("checkpoint version");
  std::vector<PixelMapping> out = get_pixels(r, cluster, count, weights, inks, heights);
  r.finish();
  return out;
}

// A block of members during its height rounds: its pixels, the members
// (indices into the cluster's list) past the margin, and how many of those
// are done.
struct BlockInProgress {
  std::vector<PixelMapping> pixels;
  std::vector<std::size_t> candidates;
  std::size_t next = 0;
};

void save_part(const std::filesystem::path& path, const BlockInProgress& part) {
  detail::ByteWriter w;
  w.put<std::uint32_t>(kCheckpointVersion);
  put_pixels(w, part.pixels);
  std::vector<std::uint64_t> candidates(part.candidates.begin(), part.candidates.end());
  w.put_vector(candidates);
  w.put<std::uint64_t>(part.next);
  write_text_atomically(path, w.bytes());
}

BlockInProgress load_part(const std::filesystem::path& path, std::uint32_t cluster, std::size_t b0, std::size_t b1,
                          std::size_t weights, std::size_t inks, std::size_t heights) {
  detail::ByteReader r(read_text_file(path), path.string());
  if (r.get<std::uint32_t>() != kCheckpointVersion) r.fail("checkpoint version");
  BlockInProgress part;
  part.pixels = get_pixels(r, cluster, b1 - b0, weights, inks, heights);
  for (const std::uint64_t i : r.get_sized_vector<std::uint64_t>(b1 - b0)) {
    if (i < b0 || i >= b1 || (!part.candidates.empty() && i <= part.candidates.back()))
      r.fail("members past the margin (" + std::to_string(b0) + " to " + std::to_string(b1 - 1) + ", increasing)");
    part.candidates.push_back(std::size_t(i));
  }
  part.next = std::size_t(r.get<std::uint64_t>());
  if (part.next > part.candidates.size()) r.fail("members past the margin done");
  r.finish();
  return part;
}

}  // namespace

void SvbrdfMappingOptions::validate() const {
  brdf.validate();
  if (!(shape_tolerance > 0.0 && shape_tolerance <= 2.0))
    throw Error("SVBRDF mapping: the shape tolerance must be in (0, 2], not " + std::to_string(shape_tolerance));
  shape_grid.validate("SVBRDF mapping: shape grid");
  if (!(height_margin >= 0.0)) throw Error("SVBRDF mapping: the height margin must be >= 0 (or infinite)");
  if (height_probes < 0 || height_probes > 1000000)
    throw Error("SVBRDF mapping: height probes must be 0 to 1000000, not " + std::to_string(height_probes));
  if (member_rounds < 1 || member_rounds > 1000)
    throw Error("SVBRDF mapping: member rounds must be 1 to 1000, not " + std::to_string(member_rounds));
  if (!(refit_tolerance > 0.0 && refit_tolerance <= 1e-3))
    throw Error("SVBRDF mapping: the refit tolerance must be in (0, 1e-3], not " + std::to_string(refit_tolerance));
  if (refit_admm_iterations < 0 || refit_admm_iterations > 100000)
    throw Error("SVBRDF mapping: refit ADMM iterations must be 0 to 100000, not " +
                std::to_string(refit_admm_iterations));
  printable.validate();
  if (block_pixels < 1 || block_pixels > (1 << 20))
    throw Error("SVBRDF mapping: block pixels must be 1 to 1048576, not " + std::to_string(block_pixels));
  if (!(checkpoint_seconds >= 0.0))
    throw Error("SVBRDF mapping: the seconds between checkpoints must be 0 or more, not " +
                std::to_string(checkpoint_seconds));
}

namespace {

// The greedy cover of step 1 over `count` BRDFs (`brdf_of(k)`, anything with
// eval_cosine); `isotropic_of(k)` says whether BRDF k is isotropic about +Z.
template <typename BrdfOf, typename IsotropicOf>
ShapeClusters cover_by_shape(std::size_t n, const BrdfOf& brdf_of, const IsotropicOf& isotropic_of,
                             const SvbrdfMappingOptions& options) {
  const AngularDomain domain = AngularDomain::from_grid(options.shape_grid);
  const std::size_t pairs = domain.pair_count(), ni = domain.incident.size();
  std::vector<float> root_w(pairs);
  for (std::size_t p = 0; p < pairs; ++p) root_w[p] = float(std::sqrt(domain.pair_weight(p % ni, p / ni)));
  const auto shape_of = [&](std::size_t k, Eigen::Ref<Eigen::VectorXf> out) {
    const auto brdf = brdf_of(k);
    for (std::size_t p = 0; p < pairs; ++p) {
      const Rgb v = brdf.eval_cosine(domain.incident.directions[p % ni], domain.outgoing.directions[p / ni]);
      out[Eigen::Index(p)] = root_w[p] * float(0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2]);
    }
    if (const float norm = out.norm(); norm > 0.0f) out /= norm;
  };
  ShapeClusters c;
  c.label.resize(n);
  Eigen::MatrixXf reps(Eigen::Index(pairs), 0);
  const float tol2 = float(options.shape_tolerance * options.shape_tolerance);
  Eigen::MatrixXf chunk;
  for (std::size_t first = 0; first < n; first += kShapeChunk) {
    const std::size_t count = std::min(kShapeChunk, n - first);
    chunk.resize(Eigen::Index(pairs), Eigen::Index(count));
    tbb::parallel_for(std::size_t(0), count, [&](std::size_t k) { shape_of(first + k, chunk.col(Eigen::Index(k))); });
    // The nearest earlier representative of each (squared distances of unit
    // or zero vectors), then, in order, those made within the chunk.
    const Eigen::Index known = reps.cols();
    std::vector<float> best(count, std::numeric_limits<float>::infinity());
    std::vector<std::uint32_t> nearest(count, 0);
    if (known > 0)
      tbb::parallel_for(std::size_t(0), count, [&](std::size_t k) {
        const Eigen::VectorXf d = (reps.colwise() - chunk.col(Eigen::Index(k))).colwise().squaredNorm();
        Eigen::Index at = 0;
        best[k] = d.minCoeff(&at);
        nearest[k] = std::uint32_t(at);
      });
    for (std::size_t k = 0; k < count; ++k) {
      for (Eigen::Index r = known; r < reps.cols(); ++r)
        if (const float d = (reps.col(r) - chunk.col(Eigen::Index(k))).squaredNorm(); d < best[k]) {
          best[k] = d;
          nearest[k] = std::uint32_t(r);
        }
      if (best[k] < tol2) {
        c.label[first + k] = nearest[k];
        continue;
      }
      c.label[first + k] = std::uint32_t(reps.cols());
      c.representative.push_back(std::uint32_t(first + k));
      reps.conservativeResize(Eigen::NoChange, reps.cols() + 1);
      reps.col(reps.cols() - 1) = chunk.col(Eigen::Index(k));
    }
  }
  c.isotropic.assign(c.representative.size(), true);
  for (std::size_t k = 0; k < n; ++k)
    if (c.isotropic[c.label[k]] && !isotropic_of(k)) c.isotropic[c.label[k]] = false;
  return c;
}

}  // namespace

ShapeClusters cluster_by_shape(const Svbrdf& svbrdf, const SvbrdfMappingOptions& options) {
  options.validate();
  if (svbrdf.pixel_count() == 0) throw Error("SVBRDF mapping: the SVBRDF has no pixels");
  return cover_by_shape(
      svbrdf.pixel_count(), [&](std::size_t p) { return pixel_brdf(svbrdf, p); },
      [&](std::size_t p) { return pixel_brdf(svbrdf, p).isotropic(); }, options);
}

ErrorDistribution error_distribution(std::vector<double> errors) {
  ErrorDistribution d;
  if (errors.empty()) return d;
  std::sort(errors.begin(), errors.end());
  for (double e : errors) d.mean += e / double(errors.size());
  const auto at = [&](double q) { return errors[std::size_t(q * double(errors.size() - 1) + 0.5)]; };
  d.median = at(0.5);
  d.p95 = at(0.95);
  d.max = errors.back();
  return d;
}

std::size_t estimate_svbrdf_mapping_bytes(const Svbrdf& svbrdf, const gamut::Gamut& gamut,
                                          const SvbrdfMappingOptions& options) {
  const int facets = options.brdf.geometry.facet_count(), terms = int(gamut.data().basis.size());
  const std::size_t pairs = std::size_t(options.brdf.error_grid.size()) * std::size_t(options.brdf.error_grid.size());
  // One design at a time, its classes all the pairs when any pixel is
  // anisotropic; its visibility (masks and visible pairs); per pixel its
  // weights, inks and bookkeeping; the representatives' work on every thread.
  const std::size_t design = SharedWeightDesign::bytes_for(pairs, facets, terms);
  const std::size_t visibility = std::size_t(facets) * pairs * (sizeof(std::uint32_t) + sizeof(float));
  const std::size_t per_pixel = sizeof(PixelMapping) + std::size_t(facets) * terms * sizeof(double) +
                                std::size_t(facets) * gamut.data().channels.size() + 64;
  const std::size_t threads = std::size_t(std::max(1, tbb::this_task_arena::max_concurrency()));
  return design + visibility + svbrdf.pixel_count() * per_pixel + threads * (visibility + 3 * pairs * sizeof(double));
}

namespace {

// One stage's two tiers (steps 1 and 2 above) over the pixels `mapped`,
// clustered by `clusters` (labels and representatives index `mapped`):
// `target_of(pixel)` is the BRDF a pixel's patch must reproduce, and
// `rep_start(pixel, target, before, before_pixel, starts)` a representative's
// patch, `before` the finished patch of the representative before it in its
// chain (null for a chain's first), `starts` a checkpoint file for its work
// so far (empty without checkpoints). `chains` lists every cluster once; chains run
// in parallel, each in its order. Appends the clusters to `result` (their
// labels offset by the clusters it holds) and fills its pixels of `mapped`.
template <typename TargetOf, typename RepStart>
void map_tiers(std::span<const std::uint32_t> mapped, const ShapeClusters& clusters,
               std::span<const std::vector<std::size_t>> chains, const TargetOf& target_of, const RepStart& rep_start,
               const gamut::Gamut& gamut, const SvbrdfMappingOptions& options, const MappingDomains& domains,
               const SvbrdfProgress& progress, SvbrdfMappingTimes& t, SvbrdfMappingResult& result) {
  const auto& basis = gamut.data().basis;
  const int terms = int(basis.size());
  const std::size_t channels = gamut.data().channels.size();
  const auto& dir = options.checkpoint_dir;
  if (!dir.empty()) std::filesystem::create_directories(dir);
  const auto clock = [] { return std::chrono::steady_clock::now(); };
  const auto since = [](auto t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  const std::size_t k = clusters.representative.size(), n = mapped.size();
  const std::uint32_t offset = std::uint32_t(result.cluster_heights.size());
  for (std::size_t c = 0; c < k; ++c) {
    result.clusters.representative.push_back(mapped[clusters.representative[c]]);
    result.clusters.isotropic.push_back(clusters.isotropic[c]);
  }

  // Representatives.
  auto t0 = clock();
  std::vector<BiscalePatch> reps(k);
  std::atomic<std::size_t> done{0};
  std::mutex report;
  const auto tick = [&](int stage, std::size_t total, std::size_t add) {
    const std::size_t d = done += add;
    if (progress) {
      const std::lock_guard lock(report);
      progress(stage, d, total);
    }
  };
  tbb::parallel_for(std::size_t(0), chains.size(), [&](std::size_t chain) {
    const BiscalePatch* before = nullptr;
    std::uint32_t before_pixel = 0;
    for (const std::size_t c : chains[chain]) {
      const std::filesystem::path file = dir.empty() ? std::filesystem::path() : rep_file(dir, c);
      const std::uint32_t pixel = mapped[clusters.representative[c]];
      if (!file.empty() && std::filesystem::exists(file)) {
        reps[c] = load_rep(file, options.brdf, terms);
      } else {
        reps[c] = rep_start(pixel, sample_target(target_of(pixel), domains), before, before_pixel,
                            dir.empty() ? std::filesystem::path() : starts_file(dir, c));
        if (!file.empty()) save_rep(file, reps[c]);
      }
      before = &reps[c];
      before_pixel = pixel;
      tick(0, k, 1);
    }
  });
  for (const BiscalePatch& p : reps) result.cluster_heights.push_back(p.field);
  t.representatives += since(t0);

  // Every pixel on its cluster's heights, cluster by cluster (one design held).
  std::vector<std::vector<std::uint32_t>> members(k);
  for (std::size_t i = 0; i < n; ++i) members[clusters.label[i]].push_back(mapped[i]);
  const PairClasses isotropic = PairClasses::isotropic(options.brdf.error_grid);
  BrdfMappingOptions member_options = options.brdf;
  member_options.max_rounds = options.member_rounds;
  const std::size_t weight_count = std::size_t(options.brdf.geometry.n_h * options.brdf.geometry.n_h * 2) * terms;
  const std::size_t ink_count = weight_count / std::size_t(terms) * channels;
  const std::size_t height_count = std::size_t((options.brdf.geometry.n_h + 1) * (options.brdf.geometry.n_h + 1));
  const VisibilityOptions reported{options.brdf.error_subdivisions};
  done = 0;
  // One design's memory for every cluster (SharedWeightDesign::rebuild).
  std::optional<SharedWeightDesign> design;
  detail::CheckpointTimer timer(options.checkpoint_seconds);
  for (std::size_t c = 0; c < k; ++c) {
    const auto& list = members[c];
    const std::uint32_t label = offset + std::uint32_t(c);
    const std::uint32_t rep_pixel = mapped[clusters.representative[c]];
    const std::size_t blocks =
        (list.size() + std::size_t(options.block_pixels) - 1) / std::size_t(options.block_pixels);
    std::vector<std::size_t> todo;
    for (std::size_t b = 0; b < blocks; ++b) {
      const std::size_t b0 = b * std::size_t(options.block_pixels),
                        b1 = std::min(list.size(), b0 + std::size_t(options.block_pixels));
      const std::filesystem::path file = dir.empty() ? std::filesystem::path() : block_file(dir, c, b);
      if (file.empty() || !std::filesystem::exists(file)) {
        todo.push_back(b);
        continue;
      }
      std::vector<PixelMapping> loaded = load_block(file, label, b1 - b0, weight_count, ink_count, height_count);
      for (std::size_t i = b0; i < b1; ++i) result.pixels[list[i]] = std::move(loaded[i - b0]);
      tick(1, n, b1 - b0);
    }
    if (todo.empty()) continue;
    auto td = clock();
    const HeightField& field = reps[c].field;
    const FacetVisibility visibility(field, domains.error, reported);
    PairClasses classes = clusters.isotropic[c] ? isotropic : PairClasses::identity(domains.error);
    if (design)
      design->rebuild(field, visibility, domains.error, basis, std::move(classes));
    else
      design.emplace(field, visibility, domains.error, basis, std::move(classes));
    const Eigen::VectorXd start = reps[c].weights.transpose().reshaped();
    const auto refit_of = [&](const auto& brdf, const Eigen::VectorXd& warm) {
      const WeightNormalEquations eq = design->equations(sample_classes(brdf, domains.error, design->classes()));
      return std::pair(eq, refit_weights(*design, eq, warm, options.refit_tolerance, options.refit_admm_iterations));
    };
    // The representative's own refit: what members are measured against.
    const double rep_error = refit_of(target_of(rep_pixel), start).second.error;
    t.designs += since(td);
    td = clock();
    for (std::size_t b : todo) {
      const std::size_t b0 = b * std::size_t(options.block_pixels),
                        b1 = std::min(list.size(), b0 + std::size_t(options.block_pixels));
      // A pixel's inks, for the equations of the heights it keeps, from
      // `from_inks` (lookup entries) where they beat its nearest inks;
      // returns the entries.
      const auto finish = [&](const WeightNormalEquations& eq, PixelMapping& out, std::span<const int> from_inks) {
        const PrintableWeights printed = printable_weights(eq, out.weights, gamut, options.printable, from_inks);
        out.printed_error = printed.error;
        out.inks.clear();
        std::vector<int> entries;
        for (const gamut::InkMatch& m : printed.facets) {
          out.inks.insert(out.inks.end(), m.ink.begin(), m.ink.end());
          entries.push_back(m.entry);
        }
        return entries;
      };
      // A block killed during its height rounds goes on from its last save.
      const std::filesystem::path part_path = dir.empty() ? std::filesystem::path() : part_file(dir, c, b);
      std::vector<std::size_t> candidates;
      std::size_t next = 0;
      if (!part_path.empty() && std::filesystem::exists(part_path)) {
        BlockInProgress part = load_part(part_path, label, b0, b1, weight_count, ink_count, height_count);
        for (std::size_t i = b0; i < b1; ++i) result.pixels[list[i]] = std::move(part.pixels[i - b0]);
        candidates = std::move(part.candidates);
        next = part.next;
      } else {
        // Chains of consecutive members (neighbours in the image, most
        // alike), each refit and ink descent started at the one before; the
        // chains in parallel.
        const std::size_t chains = (b1 - b0 + kChain - 1) / kChain;
        tbb::parallel_for(std::size_t(0), chains, [&](std::size_t chain) {
          Eigen::VectorXd warm = start;
          std::vector<int> warm_inks;
          for (std::size_t i = b0 + chain * kChain; i < std::min(b1, b0 + (chain + 1) * kChain); ++i) {
            auto [eq, refit] = refit_of(target_of(list[i]), warm);
            warm = refit.weights;
            PixelMapping& out = result.pixels[list[i]];
            out = {};
            out.cluster = label;
            out.weights = std::move(refit.weights);
            out.mapped_error = refit.error;
            warm_inks = finish(eq, out, warm_inks);
          }
        });
        for (std::size_t i = b0; i < b1; ++i)
          if (list[i] != rep_pixel && result.pixels[list[i]].mapped_error > rep_error + options.height_margin)
            candidates.push_back(i);
      }
      const auto block_pixels = [&] {
        std::vector<PixelMapping> block;
        for (std::size_t i = b0; i < b1; ++i) block.push_back(result.pixels[list[i]]);
        return block;
      };
      // Height rounds for members past the margin, in pixel order: the first
      // `height_probes` of a cluster try; the rest only if one of those kept
      // its own heights (where colour, not shape, limits a cluster, its
      // members' own heights gain nothing). The tally is that of the
      // cluster's earlier blocks and this one's done, whatever the threads
      // or resumes; the rounds run a chunk at a time between saves, which
      // changes which of them run in no case (the tally only grows).
      std::size_t tried = 0, kept = 0;
      const auto count = [&](std::size_t i) {
        tried += result.pixels[list[i]].height_rounds ? 1 : 0;
        kept += result.pixels[list[i]].own_heights.empty() ? 0 : 1;
      };
      for (std::size_t i = 0; i < b0; ++i) count(i);
      for (std::size_t k = 0; k < next; ++k) count(candidates[k]);
      const std::size_t probes = std::size_t(options.height_probes);
      while (next < candidates.size()) {
        const std::size_t budget = kept > 0 ? candidates.size() : probes - std::min(tried, probes);
        if (budget == 0) break;
        const std::size_t end = std::min({candidates.size(), next + budget, next + timer.chunk()});
        tbb::parallel_for(next, end, [&](std::size_t k) {
          const std::size_t i = candidates[k];
          PixelMapping& out = result.pixels[list[i]];
          out.height_rounds = true;
          const MappingTarget target = sample_target(target_of(list[i]), domains);
          const BrdfMappingResult own = refine_patch(reps[c], target, basis, member_options, domains);
          if (!(own.error < out.mapped_error - 0.5 * options.height_margin)) return;
          const WeightNormalEquations eq =
              weight_normal_equations(own.patch.field, FacetVisibility(own.patch.field, domains.error, reported),
                                      domains.error, basis, target.error);
          BISCALE_CHECK(own.patch.field.diagonals() == reps[c].field.diagonals());  // own heights: the cluster's cells
          out.own_heights = own.patch.field.heights();
          out.weights = own.patch.weights.transpose().reshaped();
          out.mapped_error = weights_error(eq, out.weights);
          finish(eq, out, {});
        });
        for (std::size_t k = next; k < end; ++k) count(candidates[k]);
        next = end;
        if (!part_path.empty() && next < candidates.size() && timer.due()) {
          save_part(part_path, {block_pixels(), candidates, next});
          timer.saved();
        }
      }
      if (!dir.empty()) {
        save_block(block_file(dir, c, b), block_pixels());
        std::filesystem::remove(part_path);
        timer.saved();
      }
      tick(1, n, b1 - b0);
    }
    t.members += since(td);
  }
  for (const std::uint32_t p : mapped) {
    result.clusters.label[p] = result.pixels[p].cluster;
    result.height_refits += result.pixels[p].height_rounds ? 1 : 0;
    result.own_heights += result.pixels[p].own_heights.empty() ? 0 : 1;
  }
  result.pixels_mapped += n;
}

// Stage 2's chains of representatives: those of one tile and one unrotated
// cluster, in serpentine order over the tile, so that each starts from a
// neighbour's refined patch turned into its own frame. That start lies far
// closer to its optimum than its unrotated patch turned by the whole frame,
// whose resampling loses most where the tangent spins.
std::vector<std::vector<std::size_t>> frame_chains(const Svbrdf& svbrdf, std::span<const std::uint32_t> framed,
                                                   const ShapeClusters& clusters,
                                                   const SvbrdfMappingResult& unrotated) {
  const int tiles_x = (svbrdf.width + kFrameTile - 1) / kFrameTile;
  // (tile, unrotated cluster, serpentine place in the tile, cluster)
  std::vector<std::array<std::int64_t, 4>> order;
  for (std::size_t c = 0; c < clusters.representative.size(); ++c) {
    const std::uint32_t p = framed[clusters.representative[c]];
    const int x = int(p % std::size_t(svbrdf.width)), y = int(p / std::size_t(svbrdf.width));
    const int row = y % kFrameTile, column = x % kFrameTile;
    order.push_back({std::int64_t(y / kFrameTile) * tiles_x + x / kFrameTile, unrotated.pixels[p].cluster,
                     row * kFrameTile + (row % 2 == 0 ? column : kFrameTile - 1 - column), std::int64_t(c)});
  }
  std::sort(order.begin(), order.end());
  std::vector<std::vector<std::size_t>> chains;
  for (std::size_t i = 0; i < order.size(); ++i) {
    if (i == 0 || order[i][0] != order[i - 1][0] || order[i][1] != order[i - 1][1]) chains.emplace_back();
    chains.back().push_back(std::size_t(order[i][3]));
  }
  return chains;
}

}  // namespace

bool is_framed(const Svbrdf& svbrdf, std::size_t pixel) {
  const ShadingFrame frame =
      svbrdf.frame_at(int(pixel % std::size_t(svbrdf.width)), int(pixel / std::size_t(svbrdf.width)));
  return frame.normal().z() <= 1.0 - 1e-9 ||
         (!pixel_brdf(svbrdf, pixel).isotropic() && frame.tangent().x() <= 1.0 - 1e-9);
}

RotatedBrdf shading_frame_target(const Svbrdf& svbrdf, std::size_t pixel) {
  RotatedBrdf r =
      svbrdf.rotated_brdf_at(int(pixel % std::size_t(svbrdf.width)), int(pixel / std::size_t(svbrdf.width)));
  return r.brdf().isotropic() ? RotatedBrdf(r.brdf(), least_turned_frame(r.frame().normal())) : r;
}

SvbrdfMappingResult map_svbrdf(const Svbrdf& svbrdf, const gamut::Gamut& gamut, const SvbrdfMappingOptions& options,
                               const SvbrdfProgress& progress, SvbrdfMappingTimes* times) {
  options.validate();
  const auto& basis = gamut.data().basis;
  if (basis.empty()) throw Error("SVBRDF mapping: the gamut's ink basis is empty");
  const MappingDomains domains(options.brdf);
  SvbrdfMappingTimes local;
  SvbrdfMappingTimes& t = times ? *times : local;
  const auto t0 = std::chrono::steady_clock::now();
  const ShapeClusters clusters = cluster_by_shape(svbrdf, options);
  t.clustering = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<std::uint32_t> all(svbrdf.pixel_count());
  for (std::size_t p = 0; p < all.size(); ++p) all[p] = std::uint32_t(p);
  SvbrdfMappingResult result;
  result.clusters.label.resize(all.size());
  result.pixels.resize(all.size());
  // Every representative from scratch: a chain of its own.
  std::vector<std::vector<std::size_t>> chains(clusters.representative.size());
  for (std::size_t c = 0; c < chains.size(); ++c) chains[c] = {c};
  map_tiers(
      all, clusters, chains, [&](std::uint32_t p) { return pixel_brdf(svbrdf, p); },
      [&](std::uint32_t, const MappingTarget& target, const BiscalePatch*, std::uint32_t,
          const std::filesystem::path&) {
        return detail::alternate(initial_patch(target, basis, options.brdf, domains), target, basis, options.brdf,
                                 domains)
            .patch;
      },
      gamut, options, domains, progress, t, result);
  return result;
}

BiscalePatch pixel_patch(const SvbrdfMappingResult& result, std::size_t pixel) {
  const PixelMapping& p = result.pixels.at(pixel);
  HeightField field = p.own_heights.empty()
                          ? result.cluster_heights.at(p.cluster)
                          : result.cluster_heights.at(p.cluster).with_heights(p.own_heights);
  const Eigen::Index facets = field.facet_count();
  if (facets == 0 || p.weights.size() % facets != 0)
    throw Error("SVBRDF mapping: pixel " + std::to_string(pixel) + " has " + std::to_string(p.weights.size()) +
                " weights, not a multiple of its " + std::to_string(facets) + " facets");
  Eigen::MatrixXd weights = p.weights.reshaped(p.weights.size() / facets, facets).transpose();
  return {std::move(field), std::move(weights)};
}

SvbrdfMappingResult map_shading_frames(const Svbrdf& svbrdf, const gamut::Gamut& gamut,
                                       const SvbrdfMappingResult& unrotated, const SvbrdfMappingOptions& options,
                                       const SvbrdfProgress& progress, SvbrdfMappingTimes* times) {
  options.validate();
  const auto& basis = gamut.data().basis;
  if (basis.empty()) throw Error("shading-frame mapping: the gamut's ink basis is empty");
  const std::size_t n = svbrdf.pixel_count();
  if (unrotated.pixels.size() != n || unrotated.clusters.label.size() != n)
    throw Error("shading-frame mapping: the BRDF mapping holds " + std::to_string(unrotated.pixels.size()) +
                " pixels, the SVBRDF " + std::to_string(n));
  const MappingDomains domains(options.brdf);
  SvbrdfMappingTimes local;
  SvbrdfMappingTimes& t = times ? *times : local;
  const auto t0 = std::chrono::steady_clock::now();

  // Pixels in their own frame keep their BRDF mapping; of the clusters only
  // those such pixels use stay, in their order.
  std::vector<std::uint32_t> framed;
  std::vector<std::int64_t> kept(unrotated.cluster_heights.size(), -1);
  SvbrdfMappingResult result;
  result.clusters.label.resize(n);
  result.pixels.resize(n);
  const double max_tilt = options.brdf.limits.max_slope_rad;
  for (std::size_t p = 0; p < n; ++p) {
    const int x = int(p % std::size_t(svbrdf.width)), y = int(p / std::size_t(svbrdf.width));
    if (is_framed(svbrdf, p)) {
      const double tilt = std::acos(std::clamp(svbrdf.frame_at(x, y).normal().z(), -1.0, 1.0));
      if (tilt > max_tilt)
        throw Error("shading-frame mapping: pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                    "): its normal is tilted " + std::to_string(tilt * 180.0 / kPi) +
                    " degrees, more than the steepest facet the printer builds (" +
                    std::to_string(max_tilt * 180.0 / kPi) + " degrees)");
      framed.push_back(std::uint32_t(p));
      continue;
    }
    const std::uint32_t c = unrotated.pixels[p].cluster;
    if (kept.at(c) < 0) {
      kept[c] = std::int64_t(result.cluster_heights.size());
      result.cluster_heights.push_back(unrotated.cluster_heights[c]);
      result.clusters.representative.push_back(unrotated.clusters.representative[c]);
      result.clusters.isotropic.push_back(unrotated.clusters.isotropic[c]);
    }
    result.pixels[p] = unrotated.pixels[p];
    result.pixels[p].cluster = std::uint32_t(kept[c]);
    result.clusters.label[p] = std::uint32_t(kept[c]);
  }
  const auto target_of = [&](std::uint32_t p) { return shading_frame_target(svbrdf, p); };
  // A rotated lobe is isotropic about +Z only in an untilted frame, which
  // leaves no framed pixel.
  const ShapeClusters clusters = cover_by_shape(
      framed.size(), [&](std::size_t k) { return target_of(framed[k]); }, [](std::size_t) { return false; }, options);
  t.clustering = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::vector<std::vector<std::size_t>> chains = frame_chains(svbrdf, framed, clusters, unrotated);
  map_tiers(
      framed, clusters, chains, target_of,
      [&](std::uint32_t p, const MappingTarget& target, const BiscalePatch* before, std::uint32_t before_pixel,
          const std::filesystem::path& starts) {
        const ShadingFrame frame = target_of(p).frame();
        // A chain's first starts from its stage-1 patch turned by the whole
        // frame, the others from their neighbour's turned by a few degrees.
        if (before)
          return detail::alternate(rotate_patch(*before, frame, target_of(before_pixel).frame()), target, basis,
                                   options.brdf, domains)
              .patch;
        // Its restarts are checkpointed one by one.
        detail::TurnedStarts resume;
        if (!starts.empty() && std::filesystem::exists(starts))
          resume = load_starts(starts, options.brdf, int(basis.size()));
        return detail::alternate_turned(rotate_patch(pixel_patch(unrotated, p), frame),
                                        unrotated.pixels[p].mapped_error, target, basis, options.brdf, domains,
                                        std::move(resume),
                                        [&](const detail::TurnedStarts& s) {
                                          if (!starts.empty()) save_starts(starts, s);
                                        })
            .patch;
      },
      gamut, options, domains, progress, t, result);
  return result;
}

}  // namespace biscale::mapping
