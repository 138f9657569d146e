#include "biscale/capture/camera_calibration.hpp"

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "biscale/core/error.hpp"

namespace biscale::capture {

CameraCalibration calibrate_camera(const std::vector<std::pair<std::string, ImageF>>& images,
                                   const CheckerboardTarget& target, const CameraModel& camera) {
  if (target.inner_cols < 2 || target.inner_rows < 2 || !(target.square_mm > 0))
    throw Error("camera calibration: the board needs at least 2 x 2 inner corners and a positive square size");
  const cv::Size pattern(target.inner_cols, target.inner_rows);
  std::vector<cv::Point3f> board;
  for (int r = 0; r < target.inner_rows; ++r)
    for (int c = 0; c < target.inner_cols; ++c)
      board.emplace_back(float(c * target.square_mm), float(r * target.square_mm), 0.0f);
  CameraCalibration out;
  out.camera = camera;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> corners;
  for (const auto& [name, image] : images) {
    if (image.width != camera.width || image.height != camera.height)
      throw Error(name + ": the image is " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                  ", the rig's camera " + std::to_string(camera.width) + " x " + std::to_string(camera.height));
    cv::Mat grey(image.height, image.width, CV_8UC1);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        double v = 0.0;
        for (int c = 0; c < image.channels; ++c) v += image.at(x, y, c);
        grey.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(255.0 * v / image.channels);
      }
    std::vector<cv::Point2f> found;
    if (!cv::findChessboardCorners(grey, pattern, found, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      out.rejected.push_back(name);
      continue;
    }
    cv::cornerSubPix(grey, found, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    corners.push_back(std::move(found));
    object.push_back(board);
    out.used.push_back(name);
  }
  if (corners.size() < 3) {
    std::string names;
    for (const auto& n : out.rejected) names += (names.empty() ? "" : ", ") + n;
    throw Error("camera calibration: the " + std::to_string(target.inner_cols) + " x " +
                std::to_string(target.inner_rows) + " board was found in " + std::to_string(corners.size()) +
                " image(s), at least 3 are needed" + (names.empty() ? "" : "; not found in: " + names));
  }
  // The rig's intrinsics use OpenCV's pixel convention (centres at integers).
  cv::Mat k = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  cv::Mat dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat std_intrinsics, std_extrinsics, per_view;
  out.rms_px =
      cv::calibrateCamera(object, corners, cv::Size(camera.width, camera.height), k, dist, rvecs, tvecs, std_intrinsics,
                          std_extrinsics, per_view, cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3);
  for (int v = 0; v < per_view.rows; ++v) out.view_rms_px.push_back(per_view.at<double>(v));
  out.camera.fx = k.at<double>(0, 0);
  out.camera.fy = k.at<double>(1, 1);
  out.camera.cx = k.at<double>(0, 2);
  out.camera.cy = k.at<double>(1, 2);
  for (int d = 0; d < 5; ++d) out.camera.distortion[std::size_t(d)] = dist.at<double>(d);
  return out;
}

}  // namespace biscale::capture
