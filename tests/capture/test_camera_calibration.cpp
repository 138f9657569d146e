#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <opencv2/calib3d.hpp>

#include "../core/test_util.hpp"
#include "biscale/capture/camera_calibration.hpp"

namespace biscale::capture {
namespace {

// A picture of a 10 x 7-square checkerboard (20 mm squares, white margin)
// through a known camera: every pixel 3 x 3 supersampled, each sample's ray
// through the lens distortion to the board plane.
ImageF render_board(const CameraModel& cam, const Mat3& r, const Vec3& t) {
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
        double v = 0.5;                                                          // background
        if (b.x() > -15 && b.x() < 215 && b.y() > -15 && b.y() < 155) v = 0.95;  // margin
        if (b.x() >= 0 && b.x() < 200 && b.y() >= 0 && b.y() < 140)
          v = (int(std::floor(b.x() / 20)) + int(std::floor(b.y() / 20))) % 2 ? 0.95 : 0.05;
        sum += v;
      }
      img.at(x, y) = float(sum / (ss * ss));
    }
  });
  return img;
}

TEST(CameraCalibration, RecoversKnownIntrinsicsFromCheckerboardRenders) {
  CameraModel truth;
  truth.width = 640;
  truth.height = 480;
  truth.fx = 760.0;
  truth.fy = 755.0;
  truth.cx = 322.3;
  truth.cy = 236.8;
  truth.distortion = {-0.12, 0.05, 0.0, 0.0, 0.0};
  std::vector<std::pair<std::string, ImageF>> images;
  const double tilts[][2] = {{0.0, 0.0},  {0.35, 0.0}, {-0.35, 0.1},  {0.0, 0.4},
                             {0.1, -0.4}, {0.3, 0.3},  {-0.3, -0.25}, {0.2, -0.2}};
  for (int v = 0; v < 8; ++v) {
    const Mat3 r = rotation_about(Vec3::UnitX(), tilts[v][0]) * rotation_about(Vec3::UnitY(), tilts[v][1]);
    const Vec3 centre_board(100, 70, 0);
    // Close enough to fill much of the frame, shifted towards its corners.
    const Vec3 t = Vec3(35.0 * (v % 3 - 1), 30.0 * (v % 2) - 15.0, 290.0 + 12 * v) - r * centre_board;
    images.emplace_back("view" + std::to_string(v) + ".png", render_board(truth, r, t));
  }
  images.emplace_back("blank.png", ImageF(640, 480, 1, 0.5f));
  CameraModel guess = truth;
  guess.fx = guess.fy = 700.0;
  guess.cx = 319.5;
  guess.cy = 239.5;
  guess.distortion = {};
  const CameraCalibration c = calibrate_camera(images, {9, 6, 20.0}, guess);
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
  const std::string e = test::error_of([&] { calibrate_camera(two, {9, 6, 20.0}, guess); });
  EXPECT_NE(e.find("found in 2 image(s), at least 3 are needed; not found in: blank.png"), std::string::npos) << e;
  EXPECT_NE(test::error_of([&] {
              calibrate_camera({{"small.png", ImageF(100, 100, 1)}}, {9, 6, 20.0}, guess);
            }).find("small.png: the image is 100 x 100"),
            std::string::npos);
}

}  // namespace
}  // namespace biscale::capture
