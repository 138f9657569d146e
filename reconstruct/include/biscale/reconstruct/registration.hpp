#pragma once
// Registration of a captured chart (paper Sec. 5, reconstruction step 1):
// the chart's fiducials are found in the session's frames, the chart's pose
// relative to the calibrated camera is solved from their corners (with the
// lens distortion), and through the rig's camera pose the chart's placement
// in the rig's world frame follows, where the light positions are known.
#include <cmath>
#include <filesystem>

#include "biscale/capture/rig.hpp"
#include "biscale/charts/chart_detection.hpp"
#include "biscale/core/image_io.hpp"

namespace biscale::reconstruct {

struct ChartPose {
  charts::ChartDetection detection;
  /// Chart millimetres (x, y, 0) to camera coordinates: X_cam = R q + t.
  Mat3 chart_to_camera_rotation = Mat3::Identity();
  Vec3 chart_to_camera_translation = Vec3::Zero();
  /// Chart millimetres to the rig's world frame.
  Mat3 chart_to_world_rotation = Mat3::Identity();
  Vec3 chart_to_world_translation = Vec3::Zero();
  double reprojection_rms_px = 0.0;  ///< of the marker corners under the pose and distortion
  /// The pose's expected error where it maps a chart point to the image:
  /// the corner noise (the rms) averaged down by the fit of its 6 parameters
  /// to 2 coordinates of every corner, sigma * sqrt(p / n).
  double position_error_px() const {
    const double n = 2.0 * double(detection.corners_mm.size());
    return n > 6.0 ? reprojection_rms_px * std::sqrt(6.0 / n) : reprojection_rms_px;
  }

  Vec3 to_world(const Eigen::Vector2d& chart_mm) const {
    return chart_to_world_rotation * Vec3(chart_mm.x(), chart_mm.y(), 0.0) + chart_to_world_translation;
  }
  /// The chart's in-plane misplacement: rotation about z (radians) and offset
  /// of its origin (mm) in the world frame.
  double in_plane_rotation() const;
  /// Angle between the chart's normal and the world's +z (radians): nonzero
  /// when the chart does not lie flat where the rig says the sample plane is.
  double tilt() const;
};

/// The mean radiance over a session's frames: every part of the chart lit at
/// some position, the best picture to find the fiducials in (fewer frames
/// leave the glossy tiles' highlight stripes in it, which costs corner
/// accuracy). Throws biscale::Error naming a missing or unreadable frame.
ImageF session_mean_image(const std::filesystem::path& session_dir);

/// Finds the chart in `image` (taken by the rig's camera) and solves its pose.
/// Throws biscale::Error naming `where` and the missing markers when the chart
/// cannot be found, or when the image does not have the rig's camera size.
ChartPose register_chart(const capture::Rig& rig, const charts::InkChart& chart, const ImageF& image,
                         const std::string& where);

}  // namespace biscale::reconstruct
