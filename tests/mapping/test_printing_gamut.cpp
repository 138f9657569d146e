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
}

}  // namespace
}  // namespace biscale::mapping
