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
#include "biscale/charts/ink_image.hpp"

namespace fs = std::filesystem;

namespace biscale::charts {
namespace {

using test::paper_options;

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

}  // namespace
}  // namespace biscale::charts
