#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <tuple>

#include "../common/chart_fixtures.hpp"
#include "../common/test_util.hpp"
#include "biscale/charts/ink_chart.hpp"
#include "biscale/charts/vernier.hpp"

namespace fs = std::filesystem;

namespace biscale::charts {
namespace {

using test::paper_options;

TEST(Vernier, TheAlignedMarkIsTheShift) {
  const VernierOptions o;
  const auto geometry = vernier_marks(o, o.geometry_interval_px);
  const auto colour = vernier_marks(o, o.colour_interval_px);
  for (int shift = -o.marks; shift <= o.marks; ++shift) {
    int best = 0, best_gap = 1 << 30;
    for (std::size_t k = 0; k < geometry.size(); ++k) {
      const int gap = std::abs(geometry[k].position_px - (colour[k].position_px + shift));
      if (gap < best_gap) {
        best_gap = gap;
        best = geometry[k].number;
      }
    }
    EXPECT_EQ(best, shift);
    EXPECT_EQ(best_gap, 0);
  }
}

TEST(Vernier, ReadingAPrintedShiftAndRegisteringUndoesIt) {
  // Rasterize both scales along x; print the colour scale s pixels off, find
  // the mark whose bars overlap, register an ink image with it, and check
  // that printing the registered image with the same misregistration puts
  // the content back where the height field expects it.
  const VernierOptions o;
  const std::vector<std::string> inks{"R", "G", "B", "W"};
  for (int s : {-7, -1, 0, 3, 10}) {
    const InkImage colour = shift_ink_image(vernier_colour_image(o, inks, "W", true), s, 0);
    // The colour bars, left to right, are marks -marks..marks (on paper the
    // technician tells them apart by their numbers).
    std::vector<int> bars;
    for (int x = 0; x < colour.coverage.width; ++x)
      if (colour.coverage.at(x, o.margin_px + 1, 0) == 255 &&
          (x == 0 || colour.coverage.at(x - 1, o.margin_px + 1, 0) == 0))
        bars.push_back(x);
    ASSERT_EQ(bars.size(), std::size_t(2 * o.marks + 1));
    int read = 99;
    for (const VernierMark& m : vernier_marks(o, o.geometry_interval_px))
      if (bars[std::size_t(m.number + o.marks)] == m.position_px) read = m.number;
    EXPECT_EQ(read, s);
    InkImage content;
    content.channels = inks;
    content.dpi = o.dpi;
    content.coverage = Image<std::uint8_t>(60, 40, 4, 0);
    for (int y = 15; y < 25; ++y)
      for (int x = 20; x < 30; ++x) content.coverage.at(x, y, 1) = 200;
    const Eigen::Vector2i shift = registration_shift(read, -read, o);
    const InkImage printed = shift_ink_image(shift_ink_image(content, shift.x(), shift.y()), s, -s);
    EXPECT_EQ(printed.coverage, content.coverage) << "shift " << s;
  }
  EXPECT_NE(test::error_of([&] { registration_shift(11, 0, o); }).find("x mark 11 is outside"), std::string::npos);
}

TEST(Vernier, GeometryDataForTheMeshWriter) {
  const VernierOptions o;
  const nlohmann::json g = vernier_geometry(o);
  ASSERT_EQ(g["axes"]["x"].size(), 21u);
  const double mm = 25.4 / 1440.0;
  EXPECT_NEAR(g["axes"]["x"][11]["offset_mm"].get<double>() - g["axes"]["x"][10]["offset_mm"].get<double>(), 11 * mm,
              1e-12);
  EXPECT_EQ(g["axes"]["x"][10]["number"], 0);
  VernierOptions bad;
  bad.geometry_interval_px = 12;
  EXPECT_THROW(bad.validate(), Error);
}

}  // namespace
}  // namespace biscale::charts
