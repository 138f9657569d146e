// Speed of BRDF mapping, printed as a table: one BRDF from scratch, and the
// per-pixel throughput on an SVBRDF with clustering (paper Sec. 4.1,
// "Subsampling"). The SVBRDF's unrotated BRDFs are used (BRDF mapping).
// Usage: bench_mapping GAMUT SVBRDF_DIR [pixels]
// e.g. samples/gamut/virtual_inks.gamut samples/svbrdf/bricks102 (64 x 64);
// `pixels` maps only the first that many pixels (row-major) of it.
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "bench_util.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_clusters.hpp"

using namespace biscale;

using bench::seconds_since;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s GAMUT SVBRDF_DIR [pixels]\n", argv[0]);
    return 2;
  }
  try {
    const gamut::Gamut g = gamut::read_gamut(argv[1]);
    const Svbrdf svbrdf = read_svbrdf(argv[2]);
    const std::size_t all = svbrdf.pixel_count();
    const std::size_t pixels = argc > 3 ? std::min<std::size_t>(all, std::size_t(std::atol(argv[3]))) : all;
    const auto& basis = g.data().basis;
    const mapping::BrdfMappingOptions options;
    const mapping::MappingDomains domains(options);

    auto t0 = std::chrono::steady_clock::now();
    std::vector<mapping::MappingTarget> targets;
    std::vector<BrdfSamples> init;
    for (std::size_t p = 0; p < pixels; ++p) {
      targets.push_back(mapping::sample_target(
          svbrdf.brdf_at(int(p % std::size_t(svbrdf.width)), int(p / std::size_t(svbrdf.width))), domains));
      init.push_back(targets.back().init);
    }
    const double sampling = seconds_since(t0);

    t0 = std::chrono::steady_clock::now();
    const mapping::BrdfMappingResult one = mapping::map_brdf(targets.front(), basis, options, domains);
    const double single = seconds_since(t0);

    const mapping::ClusterOptions cluster_options;
    t0 = std::chrono::steady_clock::now();
    const mapping::BrdfClusters clusters = mapping::cluster_brdfs(init, domains.init, cluster_options);
    const double clustering = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const auto results = mapping::map_brdfs(targets, clusters, basis, options, cluster_options, domains);
    const double mapping_time = seconds_since(t0);
    double mean = 0.0, worst = 0.0;
    for (const auto& r : results) {
      mean += r.error / double(results.size());
      worst = std::max(worst, r.error);
    }
    std::printf("BRDF mapping, %s: %zu of %zu pixels, %zu clusters (max difference %.3g)\n", argv[2], pixels, all,
                clusters.representative.size(), cluster_options.max_difference);
    std::printf("| stage | seconds |\n|---|---|\n");
    std::printf("| sampling the targets | %.2f |\n", sampling);
    std::printf("| one BRDF from scratch (%d rounds, error %.2f%%) | %.2f |\n", one.rounds, 100 * one.error, single);
    std::printf("| clustering | %.2f |\n", clustering);
    std::printf("| mapping all pixels | %.2f |\n", mapping_time);
    std::printf("| **pixels per second** (clustering + mapping) | **%.2f** |\n",
                double(pixels) / (clustering + mapping_time));
    std::printf("error over the pixels (10x40x10x40): mean %.2f%%, max %.2f%%\n", 100 * mean, 100 * worst);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_mapping: %s\n", e.what());
    return 1;
  }
  return 0;
}
