#pragma once
// What the mapping tests share: the bundled virtual gamut, known bi-scale
// materials (paper Fig. 9 protocol) and small domains for quick tests.
#include <cstdlib>
#include <random>
#include <vector>

#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"

namespace biscale::mapping::test {

// The gamut the tests map onto: the bundled 6-term virtual gamut, or the one
// that BISCALE_TEST_GAMUT names (ctest runs the mapping tests a second time
// on a 12-term gamut, so that no code path assumes the paper's N_m).
inline const gamut::Gamut& sample_gamut() {
  static const gamut::Gamut g = [] {
    const char* path = std::getenv("BISCALE_TEST_GAMUT");
    return gamut::read_gamut(path && *path ? path : BISCALE_SAMPLES_DIR "/gamut/virtual_inks.gamut");
  }();
  return g;
}
inline std::span<const CookTorrance> basis() { return sample_gamut().data().basis; }

inline Eigen::RowVectorXd printable(std::size_t entry) {
  return sample_gamut().lookup_weights().row(Eigen::Index(entry));
}

// A random periodic height field: heights in [0, amplitude] mm, opposite
// edges equal.
inline HeightField random_periodic(int n, double pitch, double amplitude, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, amplitude);
  std::vector<double> h(std::size_t((n + 1) * (n + 1)));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) h[std::size_t(j * (n + 1) + i)] = u(rng);
  for (int k = 0; k <= n; ++k) {
    h[std::size_t(k * (n + 1) + n)] = h[std::size_t(k * (n + 1))];  // x = size equals x = 0
    h[std::size_t(n * (n + 1) + k)] = h[std::size_t(k)];            // y = size equals y = 0
  }
  h[std::size_t(n * (n + 1) + n)] = h[0];
  return {{n, pitch}, h};
}

inline DirectionSet directions(std::initializer_list<std::pair<double, double>> theta_phi_deg) {
  DirectionSet s;
  for (const auto& [t, p] : theta_phi_deg) {
    s.directions.push_back(from_spherical(t * kPi / 180, p * kPi / 180));
    s.weights.push_back(1.0);
  }
  return s;
}

inline HeightField periodic(const std::vector<double>& free, int n, double pitch) {
  std::vector<double> h;
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a) h.push_back(free[std::size_t((b % n) * n + a % n)]);
  return {{n, pitch}, h};
}

// A known bi-scale material (paper Fig. 9 protocol): random periodic heights
// on the 6 x 6 grid, each facet a random printable combination of the gamut.
inline BiscalePatch random_material(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = 5;
  const double amplitude = 0.03 + 0.07 * u(rng);  // mm, against a 0.14 mm pitch
  std::vector<double> free(std::size_t(n * n));
  for (double& h : free) h = amplitude * u(rng);
  BiscalePatch patch{periodic(free, n, 0.14), {}};
  const auto entries = std::size_t(sample_gamut().lookup_weights().rows());
  patch.weights.resize(patch.field.facet_count(), Eigen::Index(basis().size()));
  for (int f = 0; f < patch.field.facet_count(); ++f)
    patch.weights.row(f) = printable(std::size_t(u(rng) * (entries - 1)));
  return patch;
}

// Targets are the materials' effective BRDFs, visibility at 256 points per
// facet (within 0.11% of the Monte Carlo tracer of test_effective_brdf.cpp).
inline MappingTarget target_of(const BiscalePatch& patch, const MappingDomains& d) {
  return {patch_brdf(patch, basis(), d.init, 16), patch_brdf(patch, basis(), d.error, 16)};
}

// Small domains keep the remaining tests quick; they check behaviour, not accuracy.
inline BrdfMappingOptions quick_options() {
  BrdfMappingOptions o;
  o.init_grid = {2, 8};
  o.error_grid = {4, 8};
  o.step_phi = 4;
  o.fit_subdivisions = 6;
  o.error_subdivisions = 8;
  o.max_rounds = 2;
  o.height_iterations = 5;
  return o;
}

}  // namespace biscale::mapping::test
