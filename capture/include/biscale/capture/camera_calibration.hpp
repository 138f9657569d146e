#pragma once
// Geometric camera calibration (Zhang's method, OpenCV): intrinsics and lens
// distortion from several views of a planar checkerboard.
#include <filesystem>
#include <string>
#include <vector>

#include "biscale/capture/rig.hpp"
#include "biscale/core/image_io.hpp"

namespace biscale::capture {

struct CheckerboardTarget {
  int inner_cols = 9;  ///< inner corners along a row
  int inner_rows = 6;  ///< inner corners along a column
  double square_mm = 10.0;
};

struct CameraCalibration {
  CameraModel camera;                       ///< the input camera with fx, fy, cx, cy and distortion replaced
  double rms_px = 0.0;                      ///< reprojection error over all views
  std::vector<double> view_rms_px;          ///< per view used
  std::vector<std::string> used, rejected;  ///< image names; rejected: the board was not found
};

/// Finds the board's inner corners (sub-pixel) in each image and solves the
/// intrinsics and the k1, k2, p1, p2 distortion (k3 is held at 0: it only
/// pays for wide-angle lenses and otherwise trades off against k1, k2). Throws biscale::Error
/// when the images differ in size from `camera`, or fewer than 3 show the
/// whole board (naming them).
CameraCalibration calibrate_camera(const std::vector<std::pair<std::string, ImageF>>& images,
                                   const CheckerboardTarget& target, const CameraModel& camera);

}  // namespace biscale::capture
