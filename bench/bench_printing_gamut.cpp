// The printing gamut of paper Fig. 10, measured: a grid of isotropic
// Cook-Torrance targets in the (specular roughness, specular albedo) plane,
// each mapped by inks alone (a flat patch of one ink combination), by heights
// alone (a height field of one ink combination) and as bi-scale patches
// (mapping/printing_gamut.hpp), with the default mapping options; prints
// every target's printed errors, the area each mode reproduces below the
// bound, and writes the plane as a picture (mapping::plot_printing_gamut:
// orange where inks reach a target, dark blue heights, light blue bi-scale
// only, grey none; each cell labelled with its bi-scale error).
// Usage: bench_printing_gamut GAMUT OUT.png [R_MIN R_MAX R_COUNT A_MIN A_MAX A_COUNT [KD [KS_COLOUR]]]
// (default 0.1 0.8 8 0.05 0.35 7 0.05, grey), KD and KS_COLOUR a value or
// R,G,B (e.g. the virtual ink set's base coat: 0.0652,0.0579,0.041 and
// 0.952,0.8,0.536).
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench_util.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/printing_gamut.hpp"

using namespace biscale;

namespace {

// "V" or "R,G,B".
Rgb colour(const char* text) {
  double r = 0, g = 0, b = 0;
  const int n = std::sscanf(text, "%lf,%lf,%lf", &r, &g, &b);
  if (n == 1) return Rgb::Constant(r);
  if (n == 3) return Rgb(r, g, b);
  throw Error(std::string("not a value or R,G,B: ") + text);
}

std::vector<double> axis(double lo, double hi, int count) {
  std::vector<double> v;
  for (int k = 0; k < count; ++k) v.push_back(count == 1 ? lo : lo + (hi - lo) * k / (count - 1));
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 && (argc < 9 || argc > 11)) {
    std::fprintf(stderr, "usage: %s GAMUT OUT.png [R_MIN R_MAX R_COUNT A_MIN A_MAX A_COUNT [KD [KS_COLOUR]]]\n",
                 argv[0]);
    return 2;
  }
  try {
    const gamut::Gamut g = gamut::read_gamut(argv[1]);
    mapping::PrintingGamutOptions o;
    const bool custom = argc >= 9;
    o.roughness = custom ? axis(std::atof(argv[3]), std::atof(argv[4]), std::atoi(argv[5])) : axis(0.1, 0.8, 8);
    o.albedo = custom ? axis(std::atof(argv[6]), std::atof(argv[7]), std::atoi(argv[8])) : axis(0.05, 0.35, 7);
    if (argc >= 10) o.diffuse = colour(argv[9]);
    if (argc == 11) o.specular_colour = colour(argv[10]);
    std::printf(
        "printing gamut: %zu x %zu Cook-Torrance targets, kd (%.3f, %.3f, %.3f), ks colour (%.3f, %.3f, %.3f), f0 "
        "%.3f, bound %.0f%%; gamut %s\n",
        o.roughness.size(), o.albedo.size(), o.diffuse[0], o.diffuse[1], o.diffuse[2], o.specular_colour[0],
        o.specular_colour[1], o.specular_colour[2], o.f0, 100 * o.bound, argv[1]);
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t last = 0;
    const mapping::PrintingGamut r = mapping::printing_gamut(g, o, [&](std::size_t d, std::size_t t) {
      if (d * 10 / t != last * 10 / t)
        std::fprintf(stderr, "  %zu/%zu targets, %.0f s\n", d, t, bench::seconds_since(t0));
      last = d;
    });
    const double seconds = bench::seconds_since(t0);
    std::printf("\n| roughness | albedo | inks | heights | bi-scale |\n|---|---|---|---|---|\n");
    for (const auto& t : r.targets)
      std::printf("| %.3f | %.3f | %.2f%% | %.2f%% | %.2f%% |\n", t.roughness, t.albedo, 100 * t.error[0],
                  100 * t.error[1], 100 * t.error[2]);
    std::printf("\n| mode | targets below %.0f%% | area (roughness x albedo) | against inks |\n|---|---|---|---|\n",
                100 * o.bound);
    for (std::size_t m = 0; m < 3; ++m)
      std::printf("| %s | %d of %zu | %.4f | %s |\n", mapping::to_string(mapping::kPrintModes[m]), r.reproduced[m],
                  r.targets.size(), r.area[m],
                  r.area[0] > 0.0 ? (std::to_string(r.area[m] / r.area[0]).substr(0, 5) + "x").c_str() : "-");
    // The same errors against other bounds (a gamut whose inks cannot make
    // the targets' lobes within the bound shows nothing at it).
    std::printf("\n| bound | inks | heights | bi-scale | bi-scale against inks |\n|---|---|---|---|---|\n");
    for (const double bound : {0.05, 0.10, 0.15, 0.20, 0.25, 0.30}) {
      std::array<int, 3> n{};
      for (const auto& t : r.targets)
        for (std::size_t m = 0; m < 3; ++m) n[m] += t.error[m] < bound;
      std::printf("| %.0f%% | %d | %d | %d | %s |\n", 100 * bound, n[0], n[1], n[2],
                  n[0] > 0 ? (std::to_string(double(n[2]) / n[0]).substr(0, 5) + "x").c_str() : "-");
    }
    std::printf("\n%.1f s, %.1f s per target (all three modes)\n", seconds, seconds / double(r.targets.size()));

    const ImageF picture = mapping::plot_printing_gamut(r, o);
    write_png(argv[2], picture);
    std::printf("wrote %s\n", argv[2]);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_printing_gamut: %s\n", e.what());
    return 1;
  }
  return 0;
}
