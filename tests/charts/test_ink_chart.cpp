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
#include "biscale/core/json_util.hpp"

namespace fs = std::filesystem;

namespace biscale::charts {
namespace {

using test::paper_options;

TEST(InkChart, EveryCombinationOnceAndTheControlsAskedFor) {
  for (bool randomize : {false, true}) {
    const InkChart chart = layout_ink_chart(paper_options(randomize));
    std::map<std::vector<int>, int> combos;
    std::map<std::string, int> controls;
    std::set<std::pair<int, int>> cells;
    for (const ChartTile& t : chart.tiles) {
      if (t.kind == "combination")
        ++combos[t.levels];
      else
        ++controls[t.control];
      EXPECT_TRUE(cells.insert({t.col, t.row}).second) << "two tiles in one cell";
    }
    EXPECT_EQ(combos.size(), 4096u);
    for (const auto& [levels, n] : combos) EXPECT_EQ(n, 1);
    EXPECT_EQ(controls["base"], 4);
    EXPECT_EQ(controls["white"], 3);
    EXPECT_EQ(chart.tiles.size(), 4103u);
  }
}

TEST(InkChart, PaperGeometryWithoutFiducials) {
  InkChartOptions o;
  o.fiducials = false;
  const InkChart chart = layout_ink_chart(o);
  EXPECT_EQ(chart.cols, 64);
  EXPECT_EQ(chart.rows, 64);
  EXPECT_EQ(chart.width_px, 1280);
  EXPECT_NEAR(chart.width_px * chart.pixel_mm(), 100.0, 1e-9);  // 10 cm
  // Chart millimetres: origin bottom-left, y up.
  EXPECT_NEAR(chart.to_mm({0.0, 1280.0}).norm(), 0.0, 1e-12);
  EXPECT_NEAR(chart.to_mm({1280.0, 0.0}).y(), 100.0, 1e-9);
}

TEST(InkChart, ShuffleDependsOnlyOnTheSeed) {
  const InkChart a = layout_ink_chart(paper_options(true)), b = layout_ink_chart(paper_options(true));
  InkChartOptions other = paper_options(true);
  other.seed = 43;
  const InkChart c = layout_ink_chart(other);
  int same_ab = 0, same_ac = 0;
  for (std::size_t k = 0; k < a.tiles.size(); ++k) {
    same_ab += a.tiles[k].levels == b.tiles[k].levels;
    same_ac += a.tiles[k].levels == c.tiles[k].levels;
  }
  EXPECT_EQ(same_ab, int(a.tiles.size()));
  EXPECT_LT(same_ac, 50);
}

TEST(InkChart, TileInteriorsOfTheWrittenImageMatchTheManifest) {
  test::TempDir dir;
  write_ink_chart(dir / "chart", layout_ink_chart(paper_options(true)), false);
  const InkImage image = read_ink_tiff(dir / "chart" / "chart.tif");
  const nlohmann::json m = json_util::parse_file(dir / "chart" / "chart.json");
  EXPECT_EQ(image.channels, (std::vector<std::string>{"R", "G", "B", "W"}));
  EXPECT_NEAR(image.dpi, m["dpi"].get<double>(), 1e-3);
  ASSERT_EQ(m["tiles"].size(), 4103u);
  for (const auto& t : m["tiles"]) {
    const auto r = t["interior_px"].get<std::vector<int>>();
    const auto values = t["values"].get<std::vector<int>>();
    for (int y = r[1]; y < r[1] + r[3]; ++y)
      for (int x = r[0]; x < r[0] + r[2]; ++x)
        for (int c = 0; c < 4; ++c) ASSERT_EQ(image.coverage.at(x, y, c), values[c]) << "tile " << t["index"];
  }
  // 8 levels of 255: 0, 36, 73, ..., 255.
  EXPECT_EQ(m["inks"]["level_values"], nlohmann::json({0, 36, 73, 109, 146, 182, 219, 255}));
  EXPECT_TRUE(fs::exists(dir / "chart" / "preview.png"));
  // The manifest reads back into the same layout.
  const InkChart back = read_chart_manifest(dir / "chart" / "chart.json");
  EXPECT_EQ(back.tiles.size(), 4103u);
  EXPECT_EQ(back.tiles[17].levels, layout_ink_chart(paper_options(true)).tiles[17].levels);
}

TEST(InkChart, ManifestEditsAndNewerVersionsAreRefused) {
  test::TempDir dir;
  InkChartOptions o;
  o.inks = InkSet::parse("R,G", 3);
  write_ink_chart(dir / "c", layout_ink_chart(o), false);
  auto m = json_util::parse_file(dir / "c" / "chart.json");
  auto edited = m;
  edited["tiles"][3]["levels"] = {2, 2};
  json_util::write_file(dir / "e.json", edited);
  EXPECT_NE(test::error_of([&] { read_chart_manifest(dir / "e.json"); }).find("tile 3 does not match"),
            std::string::npos);
  // Rectangles and the grid, which the reader once took as written.
  for (const auto& [name, pointer, value] :
       {std::tuple{"rect.json", "/tiles/5/rect_px/0", nlohmann::json(1)},
        std::tuple{"rect_mm.json", "/tiles/5/interior_mm/2", nlohmann::json(99.0)},
        std::tuple{"grid.json", "/grid/cols", nlohmann::json(0)},
        std::tuple{"marker.json", "/fiducials/markers/1/rect_px/1", nlohmann::json(-4)}}) {
    auto changed = m;
    changed[nlohmann::json::json_pointer(pointer)] = value;
    const std::filesystem::path file = dir / name;
    json_util::write_file(file, changed);
    EXPECT_NE(test::error_of([&] {
                read_chart_manifest(file);
              }).find(std::string("field ") + pointer + " does not match the layout"),
              std::string::npos)
        << name;
  }
  EXPECT_NO_THROW(read_chart_manifest(dir / "c" / "chart.json"));
  auto newer = m;
  newer["version"] = 2;
  json_util::write_file(dir / "n.json", newer);
  EXPECT_NE(test::error_of([&] { read_chart_manifest(dir / "n.json"); }).find("newer than this biscale"),
            std::string::npos);
}

TEST(InkChart, BadOptionsGiveClearErrorsAndWriteNothing) {
  test::TempDir dir;
  auto error_for = [&](InkChartOptions o) {
    return test::error_of([&] { write_ink_chart(dir / "out", layout_ink_chart(o), false); });
  };
  InkChartOptions o;
  o.inks.levels = 1;
  EXPECT_NE(error_for(o).find("1 levels per channel; expected 2 to 256"), std::string::npos);
  o = {};
  o.tile_px = 8;
  EXPECT_NE(error_for(o).find("leave no measurement interior"), std::string::npos);
  o = {};
  o.inks.levels = 40;  // 2.56 million tiles: a 32,000-pixel-wide image
  EXPECT_NE(error_for(o).find("over the 1 GiB"), std::string::npos);
  o = {};
  o.inks = InkSet{{"C", "M", "Y", "K", "W", "R", "G"}, 16};
  EXPECT_NE(error_for(o).find("at most 10,000,000 fit a chart"), std::string::npos);
  o = {};
  o.controls = {{"base", {0, 0, 0}, 2}};
  EXPECT_NE(error_for(o).find("control 'base' has 3 levels, the ink set has 4 channels"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(InkChart, OptionsAreValidatedByField) {
  EXPECT_NO_THROW(InkChartOptions{}.validate());
  InkChartOptions o;
  o.tile_px = 1;
  EXPECT_NE(test::error_of([&] { o.validate(); }).find("tile size 1 px"), std::string::npos);
  o = {};
  o.inset_px = 10;
  EXPECT_NE(test::error_of([&] { layout_ink_chart(o); }).find("inset of 10 px"), std::string::npos);
}

}  // namespace
}  // namespace biscale::charts
