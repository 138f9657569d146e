// Speed of BRDF mapping, printed as tables: one BRDF from scratch on one
// core (median of three runs), then the first stage of `biscale map` (every
// pixel's unrotated BRDF, paper Sec. 4.1 with subsampling) on a whole SVBRDF:
// per-stage times, clusters per tier, pixels per second, peak memory and the
// error distribution; with `stages` 2, stage 2 (shading frames) after it, with 3
// also stage 3 (the whole surface); and, on `check` pixels drawn at random, the
// fast path's errors against mapping each of them from scratch with the
// defaults, and with stages, on as many framed pixels, stage 2's shared
// patches against each pixel's own rotated and refined patch.
// Usage: bench_mapping GAMUT SVBRDF_DIR [check (default 64)] [seed] [stages (default 1)]
// e.g. samples/gamut/virtual_inks.gamut DIR from
// `biscale svbrdf import-pbr --set samples/ambientcg/Bricks102_1K --size 400x400`
// (or Metal049A_1K): the full-resolution sets, so that the input's pixels
// differ as the texture's do.
#include <sys/resource.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "bench_util.hpp"
#include "biscale/core/dense_products.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/ink_assignment.hpp"
#include "biscale/mapping/shading_frame_mapping.hpp"
#include "biscale/mapping/svbrdf_mapping.hpp"
#include "biscale/mapping/whole_surface.hpp"

using namespace biscale;

using bench::seconds_since;

namespace {

double peak_rss_gib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / double(1 << 20);  // kilobytes on Linux
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s GAMUT SVBRDF_DIR [check (default 64)] [seed] [stages (default 1)]\n", argv[0]);
    return 2;
  }
  try {
    const gamut::Gamut g = gamut::read_gamut(argv[1]);
    const Svbrdf svbrdf = read_svbrdf(argv[2]);
    const std::size_t check = argc > 3 ? std::size_t(std::atol(argv[3])) : 64;
    const std::uint64_t seed = argc > 4 ? std::uint64_t(std::atoll(argv[4])) : 1;
    const int stages = argc > 5 ? std::atoi(argv[5]) : 1;
    const auto& basis = g.data().basis;
    const mapping::SvbrdfMappingOptions options;
    const mapping::MappingDomains domains(options.brdf);
    const std::size_t pixels = svbrdf.pixel_count();
    const auto brdf_of = [&](std::size_t p) {
      return svbrdf.brdf_at(int(p % std::size_t(svbrdf.width)), int(p / std::size_t(svbrdf.width)));
    };

    // One BRDF from scratch, one core: the centre pixel, three times, since
    // a shared machine's speed drifts between runs of a few seconds.
    const std::size_t centre =
        std::size_t(svbrdf.height / 2) * std::size_t(svbrdf.width) + std::size_t(svbrdf.width / 2);
    mapping::BrdfMappingResult one;
    std::vector<double> single;
    {
      const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
      for (int run = 0; run < 3; ++run) {
        const auto t = std::chrono::steady_clock::now();
        one = mapping::map_brdf(mapping::sample_target(brdf_of(centre), domains), basis, options.brdf, domains);
        single.push_back(seconds_since(t));
      }
    }
    std::sort(single.begin(), single.end());

    mapping::SvbrdfMappingTimes times;
    auto t0 = std::chrono::steady_clock::now();
    // Progress on stderr, a line per tenth of each stage (the run is long).
    int last_stage = -1, last_tenth = -1;
    const auto progress = [&](int s, std::size_t done, std::size_t total) {
      const int tenth = int(10 * done / std::max<std::size_t>(1, total));
      if (s == last_stage && tenth == last_tenth) return;
      last_stage = s;
      last_tenth = tenth;
      std::fprintf(stderr, "%s %zu/%zu after %.0f s\n", s == 0 ? "representatives" : "pixels", done, total,
                   seconds_since(t0));
    };
    const mapping::SvbrdfMappingResult r = mapping::map_svbrdf(svbrdf, g, options, progress, &times);
    const double stage = seconds_since(t0);
    std::vector<double> mapped, printed;
    for (const auto& p : r.pixels) {
      mapped.push_back(p.mapped_error);
      printed.push_back(p.printed_error);
    }
    const mapping::ErrorDistribution dm = mapping::error_distribution(mapped),
                                     dp = mapping::error_distribution(printed);
    std::printf("BRDF mapping (stage 1), %s: %d x %d = %zu pixels; dense products on BLIS's %s kernels\n\n", argv[2],
                svbrdf.width, svbrdf.height, pixels, dense_kernels().c_str());
    std::printf("| step | seconds |\n|---|---|\n");
    std::printf(
        "| one BRDF from scratch, 1 thread (%d rounds, error %.2f%%), median of 3 (min, max) | %.2f (%.2f, %.2f) |\n",
        one.rounds, 100 * one.error, single[1], single[0], single[2]);
    std::printf("| clustering by lobe shape | %.2f |\n", times.clustering);
    std::printf("| representatives from scratch (%zu) | %.2f |\n", r.cluster_heights.size(), times.representatives);
    std::printf("| shared designs (%zu) | %.2f |\n", r.cluster_heights.size(), times.designs);
    std::printf("| members: weights, inks, %zu height refits (%zu kept) | %.2f |\n", r.height_refits, r.own_heights,
                times.members);
    std::printf("| **stage 1 total** | **%.2f** |\n\n", stage);
    std::printf("| figure | value |\n|---|---|\n");
    std::printf("| heights-tier clusters | %zu |\n", r.cluster_heights.size());
    std::printf("| weights-tier refits (one per pixel) | %zu |\n", pixels);
    std::printf("| **pixels per second** | **%.1f** |\n", double(pixels) / stage);
    std::printf("| peak memory (RSS) | %.2f GiB |\n\n", peak_rss_gib());
    std::printf("| error (10x40x10x40) | mean | median | p95 | max |\n|---|---|---|---|---|\n");
    std::printf("| mapped | %.2f%% | %.2f%% | %.2f%% | %.2f%% |\n", 100 * dm.mean, 100 * dm.median, 100 * dm.p95,
                100 * dm.max);
    std::printf("| printed | %.2f%% | %.2f%% | %.2f%% | %.2f%% |\n\n", 100 * dp.mean, 100 * dp.median, 100 * dp.p95,
                100 * dp.max);
    // Where printing loses most, so that the pixel can be looked at.
    std::size_t worst_gap = 0, worst_printed = 0;
    for (std::size_t p = 0; p < pixels; ++p) {
      const auto gap = [&](std::size_t q) { return r.pixels[q].printed_error - r.pixels[q].mapped_error; };
      if (gap(p) > gap(worst_gap)) worst_gap = p;
      if (r.pixels[p].printed_error > r.pixels[worst_printed].printed_error) worst_printed = p;
    }
    std::printf("| pixel (x, y) | mapped | printed |\n|---|---|---|\n");
    for (const auto& [what, p] :
         {std::pair("largest printed minus mapped", worst_gap), std::pair("largest printed error", worst_printed)})
      std::printf("| %s: (%zu, %zu) | %.2f%% | %.2f%% |\n", what, p % std::size_t(svbrdf.width),
                  p / std::size_t(svbrdf.width), 100 * r.pixels[p].mapped_error, 100 * r.pixels[p].printed_error);
    std::printf("\n");
    // Each stage's figures are written as they come: a run stopped during
    // later work keeps them.
    std::fflush(stdout);

    if (stages >= 2) {
      // Stage 2 (shading frames) from stage 1's result; with stages 3, then
      // stage 3 (the whole surface: tiling, the 2 x 2 sweeps, the boundary
      // weights against real neighbours).
      mapping::SvbrdfMappingTimes t2;
      t0 = std::chrono::steady_clock::now();
      const mapping::SvbrdfMappingResult framed = mapping::map_shading_frames(svbrdf, g, r, options, progress, &t2);
      const double stage2 = seconds_since(t0);
      std::vector<double> m2, p2;
      for (const auto& p : framed.pixels) {
        m2.push_back(p.mapped_error);
        p2.push_back(p.printed_error);
      }
      const auto row = [](const char* what, const mapping::ErrorDistribution& d) {
        std::printf("| %s | %.2f%% | %.2f%% | %.2f%% | %.2f%% |\n", what, 100 * d.mean, 100 * d.median, 100 * d.p95,
                    100 * d.max);
      };
      std::printf("Shading-frame mapping (stage 2): %zu pixels not in the identity frame\n\n", framed.pixels_mapped);
      std::printf("| step | seconds |\n|---|---|\n");
      std::printf("| clustering rotated lobes | %.2f |\n", t2.clustering);
      std::printf("| representatives rotated and refined | %.2f |\n", t2.representatives);
      std::printf("| designs | %.2f |\n", t2.designs);
      std::printf("| members: weights, inks, %zu height refits (%zu kept) | %.2f |\n", framed.height_refits,
                  framed.own_heights, t2.members);
      std::printf("| **stage 2 total** (%zu clusters, %.1f pixels/s) | **%.2f** |\n\n", framed.cluster_heights.size(),
                  double(pixels) / stage2, stage2);
      std::printf("| error (10x40x10x40) | mean | median | p95 | max |\n|---|---|---|---|---|\n");
      row("stage 2 mapped (periodic patches)", mapping::error_distribution(m2));
      row("stage 2 printed (periodic patches)", mapping::error_distribution(p2));
      std::printf("\n");
      std::fflush(stdout);

      if (check > 0 && framed.pixels_mapped > 0) {
        // Stage 2's sharing and chained starts against the paper's per-pixel
        // step: each drawn pixel's own stage-1 patch rotated into its frame
        // and refined (map_shading_frame).
        std::vector<std::size_t> candidates;
        for (std::size_t p = 0; p < pixels; ++p)
          if (mapping::is_framed(svbrdf, p)) candidates.push_back(p);
        std::mt19937_64 draw(seed);
        std::vector<std::size_t> picked;
        for (std::size_t k = 0; k < std::min(check, candidates.size()); ++k)
          picked.push_back(candidates[draw() % candidates.size()]);
        std::vector<double> own2(picked.size());
        t0 = std::chrono::steady_clock::now();
        tbb::parallel_for(std::size_t(0), picked.size(), [&](std::size_t k) {
          const RotatedBrdf target = mapping::shading_frame_target(svbrdf, picked[k]);
          own2[k] = mapping::map_shading_frame(mapping::pixel_patch(r, picked[k]), r.pixels[picked[k]].mapped_error,
                                               target.frame(), mapping::sample_target(target, domains), basis,
                                               options.brdf, domains)
                        .error;
        });
        double mean2 = 0.0, worst2 = -1.0;
        for (std::size_t k = 0; k < picked.size(); ++k) {
          const double d = framed.pixels[picked[k]].mapped_error - own2[k];
          mean2 += d / double(picked.size());
          worst2 = std::max(worst2, d);
        }
        std::printf("%zu random framed pixels (seed %llu), each its own stage 2 in %.1f s:\n\n", picked.size(),
                    static_cast<unsigned long long>(seed), seconds_since(t0));
        std::printf("| figure | points |\n|---|---|\n");
        std::printf("| stage 2 shared minus its own, mean | %+.3f |\n", 100 * mean2);
        std::printf("| stage 2 shared minus its own, worst | %+.3f |\n\n", 100 * worst2);
        std::fflush(stdout);
      }

      if (stages >= 3) {
        t0 = std::chrono::steady_clock::now();
        mapping::Surface surface =
            mapping::tile_patches(framed, svbrdf.width, svbrdf.height, int(g.data().channels.size()));
        mapping::WholeSurfaceOptions whole;
        whole.brdf = options.brdf;
        const mapping::SurfaceErrors e = mapping::map_whole_surface(surface, svbrdf, g, domains.error, whole);
        const double stage3 = seconds_since(t0);
        const mapping::SurfaceLimitsReport limits = mapping::check_limits(surface, options.brdf.limits);
        std::printf(
            "Whole surface (stage 3): %d x %d vertices, %.1f pixels/s, **%.2f s**; steepest facet %.1f deg (%zu "
            "beyond the limit), widest patch relief %.3f mm (%zu beyond); %zu sweeps kept; peak memory %.2f GiB\n\n",
            surface.columns(), surface.rows(), double(pixels) / stage3, stage3, limits.steepest_rad * 180 / kPi,
            limits.steep_facets, limits.widest_relief_mm, limits.wide_patches,
            e.sweeps.empty() ? 0 : e.sweeps.size() - 1, peak_rss_gib());
        std::printf("| error (10x40x10x40) | mean | median | p95 | max |\n|---|---|---|---|---|\n");
        row("stage 3 tiled, real neighbours", mapping::error_distribution(e.before));
        row("stage 3 sweeps and boundary weights", mapping::error_distribution(e.mapped));
        row("stage 3 printed", mapping::error_distribution(e.printed));
        std::printf("\n");
        std::fflush(stdout);
      }
    }

    if (check == 0) return 0;
    // The same pixels from scratch with the defaults.
    std::mt19937_64 rng(seed);
    std::vector<std::size_t> drawn;
    for (std::size_t k = 0; k < std::min(check, pixels); ++k) drawn.push_back(std::size_t(rng() % pixels));
    std::vector<double> own(drawn.size()), own_printed(drawn.size());
    t0 = std::chrono::steady_clock::now();
    tbb::parallel_for(std::size_t(0), drawn.size(), [&](std::size_t k) {
      const mapping::MappingTarget target = mapping::sample_target(brdf_of(drawn[k]), domains);
      const mapping::BrdfMappingResult s = mapping::map_brdf(target, basis, options.brdf, domains);
      const mapping::InkAssignment inks =
          mapping::assign_inks(s.patch, g, target.error, domains.error, options.brdf.error_subdivisions);
      own[k] = inks.error_before;
      own_printed[k] = inks.error_after;
    });
    const double from_scratch = seconds_since(t0);
    double mean = 0.0, worst = -1.0, printed_gap = 0.0, printed_worst = -1.0;
    for (std::size_t k = 0; k < drawn.size(); ++k) {
      const auto& p = r.pixels[drawn[k]];
      const double d = p.mapped_error - own[k];
      mean += d / double(drawn.size());
      worst = std::max(worst, d);
      printed_gap += (p.printed_error - p.mapped_error) / double(drawn.size());
      printed_worst = std::max(printed_worst, p.printed_error - p.mapped_error);
    }
    std::printf("%zu random pixels (seed %llu) mapped from scratch with the defaults in %.1f s:\n\n", drawn.size(),
                static_cast<unsigned long long>(seed), from_scratch);
    std::printf("| figure | points |\n|---|---|\n");
    std::printf("| fast path minus from scratch, mean | %+.3f |\n", 100 * mean);
    std::printf("| fast path minus from scratch, worst | %+.3f |\n", 100 * worst);
    std::printf("| printed minus mapped (fast path), mean | %+.3f |\n", 100 * printed_gap);
    std::printf("| printed minus mapped (fast path), worst | %+.3f |\n", 100 * printed_worst);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_mapping: %s\n", e.what());
    return 1;
  }
  return 0;
}
