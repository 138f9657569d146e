#include <gtest/gtest.h>

#include "biscale/core/error.hpp"
#include "biscale/mapping/height_field.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {
namespace {

TEST(HeightField, RefusesBadGeometryAndNonPeriodicTiling) {
  EXPECT_THROW(HeightField({0, 0.14}, {}), Error);
  EXPECT_THROW(HeightField({2, 0.14}, std::vector<double>(8, 0.0)), Error);
  std::vector<double> h(9, 0.0);
  h[2] = 0.1;  // x = size differs from x = 0
  const HeightField step({2, 0.14}, h);
  EXPECT_FALSE(step.is_periodic());
  EXPECT_THROW(RayCaster(step, Boundary::periodic), Error);
}

}  // namespace
}  // namespace biscale::mapping
