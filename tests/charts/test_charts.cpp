#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <tuple>

#include "../core/test_util.hpp"
#include "biscale/charts/chart_detection.hpp"
#include "biscale/charts/ink_chart.hpp"
#include "biscale/charts/vernier.hpp"
#include "biscale/core/json_util.hpp"

namespace fs = std::filesystem;

namespace biscale::charts {
namespace {

InkChartOptions paper_options(bool randomize) {
  InkChartOptions o;
  o.randomize = randomize;
  o.seed = 42;
  o.controls = {{"base", {0, 0, 0, 0}, 4}, {"white", {0, 0, 0, 7}, 3}};
  return o;
}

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
    json_util::write_file(dir / name, changed);
    EXPECT_NE(test::error_of([&] {
                read_chart_manifest(dir / name);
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

// The marker corners: the truth is where the warp sends the tile centres.
TEST(ChartDetection, FindsFiducialsInTheRenderAndAfterWarpBlurAndNoise) {
  const InkChart chart = layout_ink_chart(paper_options(true));
  const ImageF preview = render_preview(chart, render_ink_image(chart));
  // Straight render: image px = chart px.
  {
    const ChartDetection d = detect_chart(preview, chart, "render");
    EXPECT_EQ(d.found_ids.size(), 8u);
    double worst = 0.0;
    for (const ChartTile& t : chart.tiles)
      worst = std::max(worst, (d.project(chart.to_mm(t.rect.centre())) - t.rect.centre()).norm());
    std::printf("straight render: rms corner residual %.3f px, worst tile-centre error %.3f px\n", d.rms_residual_px,
                worst);
    EXPECT_LT(worst, 0.5);
  }
  // Perspective warp, blur and noise.
  cv::Mat src(preview.height, preview.width, CV_32FC3, const_cast<float*>(preview.data.data()));
  const std::vector<cv::Point2f> from{
      {0, 0}, {float(preview.width), 0}, {float(preview.width), float(preview.height)}, {0, float(preview.height)}};
  const std::vector<cv::Point2f> to{{120, 80}, {1490, 150}, {1420, 1380}, {60, 1300}};
  const cv::Mat h = cv::getPerspectiveTransform(from, to);
  cv::Mat warped;
  cv::warpPerspective(src, warped, h, cv::Size(1560, 1460), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                      cv::Scalar::all(0.2));
  cv::GaussianBlur(warped, warped, cv::Size(0, 0), 1.0);
  cv::Mat noise(warped.size(), warped.type());
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 0.01);
  warped += noise;
  ImageF photo(warped.cols, warped.rows, 3);
  for (int y = 0; y < warped.rows; ++y)
    std::copy_n(warped.ptr<float>(y), std::size_t(warped.cols) * 3, &photo.at(0, y));
  const ChartDetection d = detect_chart(photo, chart, "photo");
  EXPECT_EQ(d.found_ids.size(), 8u);
  double worst = 0.0;
  for (const ChartTile& t : chart.tiles) {
    // warpPerspective works on pixel centres at integers; ours are at +0.5.
    const Eigen::Vector2d c = t.rect.centre();
    cv::Mat p = h * (cv::Mat_<double>(3, 1) << c.x() - 0.5, c.y() - 0.5, 1.0);
    const Eigen::Vector2d truth(p.at<double>(0) / p.at<double>(2) + 0.5, p.at<double>(1) / p.at<double>(2) + 0.5);
    worst = std::max(worst, (d.project(chart.to_mm(c)) - truth).norm());
  }
  std::printf("warped, blurred, noisy photo: rms corner residual %.3f px, worst tile-centre error %.3f px\n",
              d.rms_residual_px, worst);
  EXPECT_LT(worst, 0.5);
}

TEST(ChartDetection, NamesTheMissingMarkers) {
  const InkChart chart = layout_ink_chart(paper_options(false));
  ImageF blank(400, 300, 1, 0.5f);
  const std::string e = test::error_of([&] { detect_chart(blank, chart, "frame_0001.exr"); });
  EXPECT_NE(e.find("frame_0001.exr: found 0 of the chart's 8 fiducial markers (missing ids 0, 1"), std::string::npos)
      << e;
}

TEST(InkImage, TiffRoundTripKeepsChannelsAndResolution) {
  test::TempDir dir;
  InkImage image;
  image.channels = {"C", "M", "Y", "K", "W"};
  image.dpi = 1440.0;
  image.coverage = Image<std::uint8_t>(37, 23, 5);
  std::mt19937 rng(3);
  for (auto& v : image.coverage.data) v = std::uint8_t(rng() & 0xff);
  write_ink_tiff(dir / "inks.tif", image);
  const InkImage back = read_ink_tiff(dir / "inks.tif");
  EXPECT_EQ(back.channels, image.channels);
  EXPECT_DOUBLE_EQ(back.dpi, 1440.0);
  EXPECT_EQ(back.coverage, image.coverage);
  EXPECT_NE(test::error_of([&] {
              require_channels(back, {"R", "G", "B", "W"}, "inks.tif");
            }).find("inks.tif: the image's inks are C,M,Y,K,W, expected R,G,B,W"),
            std::string::npos);
  std::ofstream(dir / "junk.tif") << "not a tiff";
  EXPECT_NE(test::error_of([&] { read_ink_tiff(dir / "junk.tif"); }).find("not a readable TIFF"), std::string::npos);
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

TEST(Vernier, TheAlignedMarkIsTheShift) {
  const VernierOptions o;
  const auto geometry = vernier_marks(o, o.geometry_interval_px);
  const auto colour = vernier_marks(o, o.colour_interval_px);
  for (int shift = -o.marks; shift <= o.marks; ++shift) {
    int best = 0, best_gap = 1 << 30;
    for (std::size_t k = 0; k < geometry.size(); ++k) {
      const int gap = std::abs(geometry[k].position_px - (colour[k].position_px + shift));
      if (gap < best_gap) best_gap = gap, best = geometry[k].number;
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
