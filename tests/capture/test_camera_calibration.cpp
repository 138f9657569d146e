#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>

#include "../common/test_util.hpp"
#include "biscale/capture/camera_calibration.hpp"

namespace biscale::capture {
namespace {

// A picture of a planar target through a known camera: every pixel 3 x 3
// supersampled, each sample's ray through the lens distortion to the board
// plane, where `albedo(u, v)` (millimetres) gives its brightness.
template <typename Albedo>
ImageF render_target(const CameraModel& cam, const Mat3& r, const Vec3& t, const Albedo& albedo) {
  const int ss = 3;
  std::vector<cv::Point2d> px;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      for (int sy = 0; sy < ss; ++sy)
        for (int sx = 0; sx < ss; ++sx) px.emplace_back(x - 0.5 + (sx + 0.5) / ss, y - 0.5 + (sy + 0.5) / ss);
  const cv::Matx33d k(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  std::vector<cv::Point2d> n;
  cv::undistortPoints(px, n, k, cv::Mat(1, 5, CV_64F, const_cast<double*>(cam.distortion.data())), cv::noArray(),
                      cv::noArray(), cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));
  // Board frame: X_cam = R q + t, board points q = (u, v, 0).
  const Vec3 normal = r.col(2);
  ImageF img(cam.width, cam.height, 1);
  tbb::parallel_for(0, cam.height, [&](int y) {
    for (int x = 0; x < cam.width; ++x) {
      double sum = 0.0;
      for (int s = 0; s < ss * ss; ++s) {
        const cv::Point2d& q = n[(std::size_t(y) * cam.width + x) * ss * ss + s];
        const Vec3 d(q.x, q.y, 1.0);
        const double lambda = normal.dot(t) / normal.dot(d);
        const Vec3 b = r.transpose() * (lambda * d - t);
        sum += albedo(b.x(), b.y());
      }
      img.at(x, y) = float(sum / (ss * ss));
    }
  });
  return img;
}

// A 10 x 7-square checkerboard of 20 mm squares with a white margin.
double checkerboard(double u, double v) {
  if (u >= 0 && u < 200 && v >= 0 && v < 140)
    return (int(std::floor(u / 20)) + int(std::floor(v / 20))) % 2 ? 0.95 : 0.05;
  return u > -15 && u < 215 && v > -15 && v < 155 ? 0.95 : 0.5;
}

// Views of a 200 x 140 mm target near the frame's corners.
std::vector<std::pair<Mat3, Vec3>> views() {
  const double tilts[][2] = {{0.0, 0.0},  {0.35, 0.0}, {-0.35, 0.1},  {0.0, 0.4},
                             {0.1, -0.4}, {0.3, 0.3},  {-0.3, -0.25}, {0.2, -0.2}};
  std::vector<std::pair<Mat3, Vec3>> out;
  for (int v = 0; v < 8; ++v) {
    const Mat3 r = rotation_about(Vec3::UnitX(), tilts[v][0]) * rotation_about(Vec3::UnitY(), tilts[v][1]);
    out.emplace_back(r, Vec3(35.0 * (v % 3 - 1), 30.0 * (v % 2) - 15.0, 290.0 + 12 * v) - r * Vec3(100, 70, 0));
  }
  return out;
}

CameraModel known_camera() {
  CameraModel truth;
  truth.width = 640;
  truth.height = 480;
  truth.fx = 760.0;
  truth.fy = 755.0;
  truth.cx = 322.3;
  truth.cy = 236.8;
  truth.distortion = {-0.12, 0.05, 0.0, 0.0, 0.0};
  return truth;
}

CameraModel rough_guess(const CameraModel& truth) {
  CameraModel guess = truth;
  guess.fx = guess.fy = 700.0;
  guess.cx = 319.5;
  guess.cy = 239.5;
  guess.distortion = {};
  return guess;
}

TEST(CameraCalibration, RecoversKnownIntrinsicsFromCheckerboardRenders) {
  const CameraModel truth = known_camera(), guess = rough_guess(truth);
  std::vector<std::pair<std::string, ImageF>> images;
  int v = 0;
  for (const auto& [r, t] : views())
    images.emplace_back("view" + std::to_string(v++) + ".png", render_target(truth, r, t, checkerboard));
  images.emplace_back("blank.png", ImageF(640, 480, 1, 0.5f));
  const CalibrationTarget board{CalibrationTarget::Kind::checkerboard, 9, 6, 20.0};
  const CameraCalibration c = calibrate_camera(images, board, guess);
  std::printf(
      "camera calibration (%zu views): rms %.3f px; fx %.2f (truth %.1f, %.3f%%), fy %.2f (%.3f%%), "
      "cx %.2f (%.1f), cy %.2f (%.1f), k1 %.4f (%.2f), k2 %.4f (%.2f)\n",
      c.used.size(), c.rms_px, c.camera.fx, truth.fx, 100 * (c.camera.fx / truth.fx - 1), c.camera.fy,
      100 * (c.camera.fy / truth.fy - 1), c.camera.cx, truth.cx, c.camera.cy, truth.cy, c.camera.distortion[0],
      truth.distortion[0], c.camera.distortion[1], truth.distortion[1]);
  ASSERT_EQ(c.rejected, std::vector<std::string>{"blank.png"});
  EXPECT_NEAR(c.camera.fx / truth.fx, 1.0, 0.005);
  EXPECT_NEAR(c.camera.fy / truth.fy, 1.0, 0.005);
  EXPECT_NEAR(c.camera.cx, truth.cx, 1.5);
  EXPECT_NEAR(c.camera.cy, truth.cy, 1.5);
  EXPECT_NEAR(c.camera.distortion[0], truth.distortion[0], 0.02);
  EXPECT_LT(c.rms_px, 0.2);

  // Too few usable views, named; a picture of the wrong size.
  const std::vector<std::pair<std::string, ImageF>> two = {images[0], images[1], images.back()};
  const std::string e = test::error_of([&] { calibrate_camera(two, board, guess); });
  EXPECT_NE(e.find("9 x 6 checkerboard was found in 2 image(s), at least 3 are needed; not found in: blank.png"),
            std::string::npos)
      << e;
  EXPECT_NE(test::error_of([&] {
              calibrate_camera({{"small.png", ImageF(100, 100, 1)}}, board, guess);
            }).find("small.png: the image is 100 x 100"),
            std::string::npos);
}

// The same with a ChArUco board (8 x 6 squares of 25 mm, 18 mm markers),
// drawn by OpenCV and seen through the known camera; a third of one view
// covered (ChArUco tolerates partial views).
TEST(CameraCalibration, RecoversKnownIntrinsicsFromChArUcoRenders) {
  const CameraModel truth = known_camera(), guess = rough_guess(truth);
  const double px_per_mm = 8.0;
  const auto board =
      cv::aruco::CharucoBoard::create(8, 6, 25.0f, 18.0f, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50));
  cv::Mat drawn;
  board->draw(cv::Size(int(200 * px_per_mm), int(150 * px_per_mm)), drawn, 0, 1);
  const auto albedo = [&](double u, double v, double hide_beyond) {
    const double x = u * px_per_mm, y = v * px_per_mm;
    if (u > hide_beyond) return 0.5;
    if (x < 0 || y < 0 || x >= drawn.cols || y >= drawn.rows)
      return u > -15 && u < 215 && v > -15 && v < 165 ? 0.95 : 0.5;
    return 0.05 + 0.9 * drawn.at<std::uint8_t>(int(y), int(x)) / 255.0;
  };
  std::vector<std::pair<std::string, ImageF>> images;
  int v = 0;
  for (const auto& [r, t] : views()) {
    const double hide = v == 2 ? 130.0 : 1e9;
    images.emplace_back("charuco" + std::to_string(v++) + ".png",
                        render_target(truth, r, t, [&](double a, double b) { return albedo(a, b, hide); }));
  }
  const CameraCalibration c = calibrate_camera(images, {CalibrationTarget::Kind::charuco, 8, 6, 25.0, 18.0}, guess);
  std::printf("ChArUco calibration (%zu views): rms %.3f px; fx %.2f (%.3f%%), fy %.2f (%.3f%%), cx %.2f, cy %.2f\n",
              c.used.size(), c.rms_px, c.camera.fx, 100 * (c.camera.fx / truth.fx - 1), c.camera.fy,
              100 * (c.camera.fy / truth.fy - 1), c.camera.cx, c.camera.cy);
  EXPECT_EQ(c.used.size(), 8u);
  EXPECT_NEAR(c.camera.fx / truth.fx, 1.0, 0.005);
  EXPECT_NEAR(c.camera.fy / truth.fy, 1.0, 0.005);
  EXPECT_NEAR(c.camera.cx, truth.cx, 3.0);  // the principal point is the least determined
  EXPECT_NEAR(c.camera.cy, truth.cy, 3.0);
}

}  // namespace
}  // namespace biscale::capture
