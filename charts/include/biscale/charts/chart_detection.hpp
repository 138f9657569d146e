#pragma once
// Finding a printed ink chart in a photograph by its ArUco fiducials.
#include <Eigen/Core>
#include <vector>

#include "biscale/charts/ink_chart.hpp"
#include "biscale/core/image_io.hpp"

namespace biscale::charts {

struct ChartDetection {
  /// Maps chart millimetres (x, y, 1) to image coordinates (pixel edges:
  /// pixel (i, j) covers [i, i+1) x [j, j+1)).
  Eigen::Matrix3d mm_to_image;
  std::vector<int> found_ids;
  std::vector<int> missing_ids;
  double rms_residual_px = 0.0;  ///< of the marker corners under the homography
  /// The detected marker corners: chart millimetres and image coordinates
  /// (pixel edges), for pose estimation with a calibrated camera.
  std::vector<Eigen::Vector2d> corners_mm, corners_px;

  Eigen::Vector2d project(const Eigen::Vector2d& mm) const {
    const Eigen::Vector3d p = mm_to_image * Eigen::Vector3d(mm.x(), mm.y(), 1.0);
    return p.head<2>() / p.z();
  }
};

/// Detects the chart's markers (subpixel corners) in a grey or RGB image of
/// any scale and fits the homography to all their corners. Throws
/// biscale::Error naming `where` and the missing marker ids when fewer than
/// two markers are found.
ChartDetection detect_chart(const ImageF& image, const InkChart& chart, const std::string& where);

}  // namespace biscale::charts
