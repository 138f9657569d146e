#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <array>
#include <cmath>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/printing_gamut.hpp"

namespace biscale::mapping {
namespace {

using namespace test;

TEST(PrintingGamut, AreasCountTheTargetsBelowTheBoundOnAnyThreads) {
  PrintingGamutOptions o;
  o.roughness = {0.3, 0.6};
  o.albedo = {0.1};
  o.mapping = quick_options();
  o.bound = 0.5;
  const auto run = [&](int threads) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    return printing_gamut(sample_gamut(), o);
  };
  const PrintingGamut a = run(2), b = run(1);
  ASSERT_EQ(a.targets.size(), 2u);
  for (std::size_t t = 0; t < 2; ++t) {
    EXPECT_EQ(a.targets[t].error, b.targets[t].error);
    // Each mode's patches include the one before's: a flat patch is a height
    // field of one ink, and that a bi-scale patch.
    EXPECT_LE(a.targets[t].error[1], a.targets[t].error[0]);
    EXPECT_LE(a.targets[t].error[2], a.targets[t].error[1]);
    std::printf("roughness %.2f: inks %.2f%%, heights %.2f%%, bi-scale %.2f%%\n", a.targets[t].roughness,
                100 * a.targets[t].error[0], 100 * a.targets[t].error[1], 100 * a.targets[t].error[2]);
  }
  for (std::size_t m = 0; m < 3; ++m) {
    int below = 0;
    for (const auto& t : a.targets) below += t.error[m] < o.bound;
    EXPECT_EQ(a.reproduced[m], below);
    EXPECT_DOUBLE_EQ(a.area[m], below * 0.3 * 1.0);  // one albedo: its cell is 1 high
  }
  o.roughness = {0.1, 0.2, 0.4};
  EXPECT_THROW(printing_gamut(sample_gamut(), o), Error);
  o.roughness = {0.2};
  o.albedo = {0.9};  // above f0: ks beyond 1
  EXPECT_THROW(printing_gamut(sample_gamut(), o), Error);
  o.albedo = {0.5};
  o.specular_colour = Rgb(1.0, 0.0, 1.0);
  EXPECT_THROW(printing_gamut(sample_gamut(), o), Error);
}

TEST(PrintingGamut, TargetsInTheBaseCoatsColourAreWithinTheInksReach) {
  // The virtual ink set's base coat (samples/inks/virtual_inks.json), which
  // the chart's no-ink tiles print: as a target in its own specular colour,
  // the inks alone reach it far more closely than in grey, which inks that
  // only absorb cannot make from a yellowish silver. On the 12-term gamut: no
  // 6-term basis represents the base coat's sharp lobe (issue 17).
  const gamut::Gamut g = gamut::read_gamut(BISCALE_SAMPLES_DIR "/gamut/virtual_inks_12.gamut");
  PrintingGamutOptions o;
  o.roughness = {0.195};
  o.albedo = {0.5};
  o.diffuse = Rgb(0.0652, 0.0579, 0.041);
  o.mapping = quick_options();
  const PrintingGamut grey = printing_gamut(g, o);
  o.specular_colour = Rgb(0.952, 0.8, 0.536);
  const PrintingGamut tinted = printing_gamut(g, o);
  std::printf("the base coat as a target, inks alone: grey %.2f%%, in its own colour %.2f%%\n",
              100 * grey.targets[0].error[0], 100 * tinted.targets[0].error[0]);
  EXPECT_LT(tinted.targets[0].error[0], 0.5 * grey.targets[0].error[0]);
  o.albedo = {0.6};  // its peak channel, 0.6 / f0 x 0.952 / 0.763, beyond 1
  EXPECT_THROW(printing_gamut(g, o), Error);
}

TEST(PrintingGamut, PictureColoursEachTargetByTheFirstModeThatReproducesIt) {
  // Ten targets: four reached by inks (and so by every mode), three by
  // bi-scale only, one by heights but not inks, two by none. Each class's
  // colour then covers its cells and its legend swatch, so the pixels of
  // exactly that colour rank the classes by their counts.
  PrintingGamutOptions o;
  o.roughness = {0.2, 0.3, 0.4, 0.5, 0.6};
  o.albedo = {0.1, 0.2};
  const std::array<std::array<double, 3>, 10> errors{{{0.01, 0.01, 0.01},
                                                      {0.02, 0.09, 0.02},
                                                      {0.03, 0.03, 0.01},
                                                      {0.04, 0.02, 0.02},
                                                      {0.08, 0.07, 0.04},
                                                      {0.09, 0.08, 0.03},
                                                      {0.12, 0.20, 0.049},
                                                      {0.07, 0.03, 0.03},
                                                      {0.30, 0.25, 0.06},
                                                      {20.0, 15.0, 12.0}}};
  PrintingGamut g;
  for (std::size_t t = 0; t < errors.size(); ++t) g.targets.push_back({o.roughness[t % 5], o.albedo[t / 5], errors[t]});
  const ImageF picture = plot_printing_gamut(g, o, 40);
  EXPECT_GE(picture.width, 5 * 40);
  EXPECT_GE(picture.height, 2 * 40);
  std::array<int, 4> pixels{};
  for (int y = 0; y < picture.height; ++y)
    for (int x = 0; x < picture.width; ++x)
      for (std::size_t c = 0; c < 4; ++c) {
        bool same = true;
        for (int k = 0; k < 3; ++k)
          same = same && picture.at(x, y, k) == float(srgb_to_linear(kPrintingGamutColours[c][std::size_t(k)] / 255.0));
        pixels[c] += same;
      }
  std::printf("pixels of each class: inks %d, heights %d, bi-scale only %d, none %d\n", pixels[0], pixels[1], pixels[2],
              pixels[3]);
  EXPECT_GT(pixels[1], 16 * 16 / 2);  // one cell and the swatch
  EXPECT_GT(pixels[3], pixels[1] + 40 * 40 / 2);
  EXPECT_GT(pixels[2], pixels[3] + 40 * 40 / 2);
  EXPECT_GT(pixels[0], pixels[2] + 40 * 40 / 2);
  EXPECT_EQ(plot_printing_gamut(g, o, 40), picture);  // deterministic
  EXPECT_THROW(plot_printing_gamut(g, o, 20), Error);
  g.targets.pop_back();
  EXPECT_THROW(plot_printing_gamut(g, o), Error);
}

}  // namespace
}  // namespace biscale::mapping
