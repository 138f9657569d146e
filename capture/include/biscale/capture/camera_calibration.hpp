#pragma once
// Geometric camera calibration (Zhang's method, OpenCV): intrinsics and lens
// distortion from several views of a planar checkerboard or ChArUco board.
#include <filesystem>
#include <string>
#include <vector>

#include "biscale/capture/rig.hpp"
#include "biscale/core/image_io.hpp"

namespace biscale::capture {

struct CalibrationTarget {
  enum class Kind { checkerboard, charuco };
  Kind kind = Kind::checkerboard;
  /// Checkerboard: inner corners along a row and a column. ChArUco: squares
  /// along x and y.
  int cols = 9, rows = 6;
  double square_mm = 10.0;
  double marker_mm = 0.0;  ///< ChArUco: side of the ArUco markers (DICT_4X4_50)
};

struct CameraCalibration {
  CameraModel camera;                       ///< the input camera with fx, fy, cx, cy and distortion replaced
  double rms_px = 0.0;                      ///< reprojection error over all views
  std::vector<double> view_rms_px;          ///< per view used
  std::vector<std::string> used, rejected;  ///< image names; rejected: the board was not found
};

/// Finds the board's corners (sub-pixel; ChArUco: interpolated from its
/// markers, any part of the board may be hidden) in each image and solves the
/// intrinsics and the k1, k2, p1, p2 distortion (k3 is held at 0: it only
/// pays for wide-angle lenses and otherwise trades off against k1, k2). Throws biscale::Error
/// when the images differ in size from `camera`, or fewer than 3 show the
/// board (naming those that do not).
CameraCalibration calibrate_camera(const std::vector<std::pair<std::string, ImageF>>& images,
                                   const CalibrationTarget& target, const CameraModel& camera);

}  // namespace biscale::capture
