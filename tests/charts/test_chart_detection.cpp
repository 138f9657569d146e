#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <tuple>

#include "../common/chart_fixtures.hpp"
#include "../common/test_util.hpp"
#include "biscale/charts/chart_detection.hpp"
#include "biscale/charts/ink_chart.hpp"

namespace fs = std::filesystem;

namespace biscale::charts {
namespace {

using test::paper_options;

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

}  // namespace
}  // namespace biscale::charts
