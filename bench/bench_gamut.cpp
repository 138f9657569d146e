// Speed of building a gamut and of its lookup, printed as a table.
// Usage: bench_gamut MEASUREMENTS.json [queries] [terms: N or auto, default 6]
// e.g. the demo's out/demo/measurements (4096 combinations).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include "bench_util.hpp"
#include "biscale/core/error.hpp"
#include "biscale/gamut/gamut.hpp"

using namespace biscale;

using bench::seconds_since;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MEASUREMENTS.json [queries] [terms: N or auto]\n", argv[0]);
    return 2;
  }
  const int queries = argc > 2 ? std::atoi(argv[2]) : 200000;
  try {
    gamut::GamutOptions o;
    const std::string terms = argc > 3 ? argv[3] : "6";
    if (terms == "auto")
      o.basis.size_rule = gamut::BasisSizeRule{};
    else
      o.basis.terms = std::atoi(terms.c_str());
    auto t0 = std::chrono::steady_clock::now();
    const gamut::GamutInput in = gamut::read_measurements(argv[1], o);
    const double read = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const gamut::Gamut g = gamut::build_gamut(in, o);
    const double build = seconds_since(t0);
    const auto tmp = std::filesystem::temp_directory_path() / "biscale_bench.gamut";
    t0 = std::chrono::steady_clock::now();
    gamut::write_gamut(tmp, g, true);
    const double write = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const gamut::Gamut back = gamut::read_gamut(tmp);
    const double load = seconds_since(t0);
    std::filesystem::remove(tmp);
    // Queries near printable weights (the common case) on one thread.
    std::mt19937_64 rng(1);
    std::normal_distribution<double> noise(0.0, 0.01);
    std::vector<Eigen::VectorXd> q(static_cast<std::size_t>(queries));
    for (auto& w : q) {
      w = g.lookup_weights().row(Eigen::Index(rng() % g.lookup().size())).transpose();
      for (Eigen::Index m = 0; m < w.size(); ++m) w[m] = std::max(0.0, w[m] + noise(rng));
    }
    double sink = 0.0;
    t0 = std::chrono::steady_clock::now();
    for (const auto& w : q) sink += back.lookup().query(w).error;
    const double lookup = seconds_since(t0);
    const auto& s = g.data().fit;
    std::printf("gamut: %zu measured combinations, %zu basis terms, %zu lookup entries\n", in.inks.size(),
                g.data().basis.size(), g.lookup().size());
    std::printf("%-36s %12s\n", "step", "value");
    std::printf("%-36s %12.2f\n", "read measurements (s)", read);
    std::printf("%-36s %12.2f\n", "build: basis fit + lookup table (s)", build);
    std::printf("%-36s %12.2f\n", "write gamut file (s)", write);
    std::printf("%-36s %12.2f\n", "load gamut file, rebuild table (s)", load);
    std::printf("%-36s %12.0f\n", "lookup queries / s (1 thread)", queries / lookup);
    std::printf("%-36s %11.2f%%\n", "basis fit error, mean", 100 * s.mean_error);
    std::printf("%-36s %11.2f%%\n", "basis fit error, max", 100 * s.max_error);
    std::printf("%-36s %12.4f\n", "(mean query error)", sink / queries);
    if (!s.size_curve.empty()) {
      std::printf("\n%-6s %9s %9s %9s %7s\n", "N_m", "mean", "95th", "max", "rounds");
      for (const gamut::BasisSizePoint& p : s.size_curve)
        std::printf("%-6d %8.2f%% %8.2f%% %8.2f%% %7d\n", p.terms, 100 * p.mean_error, 100 * p.p95_error,
                    100 * p.max_error, p.refine_rounds);
      std::printf("choice: %s\n", s.size_choice.c_str());
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_gamut: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
