#include "biscale/capture/camera_calibration.hpp"

#include <cmath>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "biscale/core/error.hpp"

namespace biscale::capture {

CameraCalibration calibrate_camera(const std::vector<std::pair<std::string, ImageF>>& images,
                                   const CalibrationTarget& target, const CameraModel& camera) {
  const bool charuco = target.kind == CalibrationTarget::Kind::charuco;
  if (target.cols < 2 || target.rows < 2 || !(target.square_mm > 0))
    throw Error("camera calibration: the board needs at least 2 x 2 corners (squares) and a positive square size");
  if (charuco && !(target.marker_mm > 0 && target.marker_mm < target.square_mm))
    throw Error("camera calibration: ChArUco markers must be smaller than the squares");
  const std::string board_name = std::to_string(target.cols) + " x " + std::to_string(target.rows) +
                                 (charuco ? " ChArUco board" : " checkerboard");
  const cv::Ptr<cv::aruco::CharucoBoard> board =
      charuco
          ? cv::aruco::CharucoBoard::create(target.cols, target.rows, float(target.square_mm), float(target.marker_mm),
                                            cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50))
          : nullptr;
  std::vector<cv::Point3f> grid;
  for (int r = 0; r < target.rows; ++r)
    for (int c = 0; c < target.cols; ++c)
      grid.emplace_back(float(c * target.square_mm), float(r * target.square_mm), 0.0f);
  CameraCalibration out;
  out.camera = camera;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<cv::Mat> charuco_corners, charuco_ids;
  for (const auto& [name, image] : images) {
    if (image.width != camera.width || image.height != camera.height)
      throw Error(name + ": the image is " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                  ", the rig's camera " + std::to_string(camera.width) + " x " + std::to_string(camera.height));
    ImageU8 grey8 = detector_grey(image);
    const cv::Mat grey(grey8.height, grey8.width, CV_8UC1, grey8.data.data());
    if (charuco) {
      std::vector<std::vector<cv::Point2f>> marker_corners;
      std::vector<int> marker_ids;
      cv::aruco::detectMarkers(grey, board->dictionary, marker_corners, marker_ids);
      cv::Mat cc, ci;
      if (marker_ids.empty() ||
          cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, board, cc, ci) < 6) {
        out.rejected.push_back(name);
        continue;
      }
      charuco_corners.push_back(cc);
      charuco_ids.push_back(ci);
    } else {
      std::vector<cv::Point2f> found;
      if (!cv::findChessboardCorners(grey, cv::Size(target.cols, target.rows), found,
                                     cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
        out.rejected.push_back(name);
        continue;
      }
      cv::cornerSubPix(grey, found, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
      corners.push_back(std::move(found));
      object.push_back(grid);
    }
    out.used.push_back(name);
  }
  if (out.used.size() < 3) {
    std::string names;
    for (const auto& n : out.rejected) names += (names.empty() ? "" : ", ") + n;
    throw Error("camera calibration: the " + board_name + " was found in " + std::to_string(out.used.size()) +
                " image(s), at least 3 are needed" + (names.empty() ? "" : "; not found in: " + names));
  }
  // The rig's intrinsics use OpenCV's pixel convention (centres at integers).
  cv::Mat k = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  cv::Mat dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat std_intrinsics, std_extrinsics, per_view;
  const int flags = cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3;
  const cv::Size size(camera.width, camera.height);
  out.rms_px = charuco ? cv::aruco::calibrateCameraCharuco(charuco_corners, charuco_ids, board, size, k, dist, rvecs,
                                                           tvecs, std_intrinsics, std_extrinsics, per_view, flags)
                       : cv::calibrateCamera(object, corners, size, k, dist, rvecs, tvecs, std_intrinsics,
                                             std_extrinsics, per_view, flags);
  for (int v = 0; v < per_view.rows; ++v) out.view_rms_px.push_back(per_view.at<double>(v));
  out.camera.fx = k.at<double>(0, 0);
  out.camera.fy = k.at<double>(1, 1);
  out.camera.cx = k.at<double>(0, 2);
  out.camera.cy = k.at<double>(1, 2);
  for (int d = 0; d < 5; ++d) out.camera.distortion[std::size_t(d)] = dist.at<double>(d);
  return out;
}

}  // namespace biscale::capture
