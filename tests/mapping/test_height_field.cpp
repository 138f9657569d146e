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
  EXPECT_THROW(HeightField({2, 0.14}, std::vector<double>(9, 0.0), std::vector<Diagonal>(3)), Error);
}

// Each cell's two facets cover it along its own diagonal, wound
// counter-clockwise; other heights keep the diagonals.
TEST(HeightField, EachCellIsSplitAlongItsOwnDiagonal) {
  std::vector<double> h(9);
  for (std::size_t v = 0; v < h.size(); ++v) h[v] = 0.01 * double(v * v % 7);
  const HeightField f({2, 0.1}, h, {Diagonal::rising, Diagonal::falling, Diagonal::falling, Diagonal::rising});
  using Corners = std::array<std::array<int, 2>, 3>;
  EXPECT_EQ(f.facet_vertex_indices(0), (Corners{{{0, 0}, {1, 0}, {1, 1}}}));
  EXPECT_EQ(f.facet_vertex_indices(1), (Corners{{{0, 0}, {1, 1}, {0, 1}}}));
  EXPECT_EQ(f.facet_vertex_indices(2), (Corners{{{1, 0}, {2, 0}, {1, 1}}}));  // cell (1, 0), falling
  EXPECT_EQ(f.facet_vertex_indices(3), (Corners{{{2, 0}, {2, 1}, {1, 1}}}));
  EXPECT_EQ(f.facet_vertex_indices(4), (Corners{{{0, 1}, {1, 1}, {0, 2}}}));  // cell (0, 1), falling
  EXPECT_EQ(f.facet_vertex_indices(5), (Corners{{{1, 1}, {1, 2}, {0, 2}}}));
  double area = 0.0;
  for (int k = 0; k < f.facet_count(); ++k) {
    EXPECT_GT(f.facet_normal(k).z(), 0.0) << "facet " << k;
    area += f.facet_area(k) * f.facet_normal(k).z();  // the projected areas tile the square
  }
  EXPECT_NEAR(area, 0.2 * 0.2, 1e-15);
  // Which facet holds a point of a cell.
  EXPECT_EQ(cell_facet_at(Diagonal::rising, 0.7, 0.2), 0);
  EXPECT_EQ(cell_facet_at(Diagonal::rising, 0.2, 0.7), 1);
  EXPECT_EQ(cell_facet_at(Diagonal::falling, 0.2, 0.3), 0);
  EXPECT_EQ(cell_facet_at(Diagonal::falling, 0.8, 0.7), 1);
  const HeightField g = f.with_heights(std::vector<double>(9, 0.0));
  EXPECT_EQ(g.diagonals(), f.diagonals());
  EXPECT_EQ(HeightField::flat({2, 0.1}).diagonal(1, 1), Diagonal::rising);
}

}  // namespace
}  // namespace biscale::mapping
