#include <gtest/gtest.h>
#include <tbb/global_control.h>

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

}  // namespace
}  // namespace biscale::mapping
