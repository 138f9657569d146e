#include "biscale/reconstruct/registration.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "biscale/capture/session.hpp"
#include "biscale/core/error.hpp"

namespace fs = std::filesystem;

namespace biscale::reconstruct {

double ChartPose::in_plane_rotation() const {
  return std::atan2(chart_to_world_rotation(1, 0), chart_to_world_rotation(0, 0));
}

double ChartPose::tilt() const { return std::acos(std::clamp(chart_to_world_rotation(2, 2), -1.0, 1.0)); }

ImageF session_mean_image(const fs::path& session_dir) {
  const capture::Session session = capture::read_session(session_dir);
  if (session.frames.empty()) throw Error((session_dir / "session.json").string() + ": the session has no frames");
  std::vector<fs::path> files;
  for (const auto& f : session.frames) files.push_back(f.file);
  ImageF mean;
  capture::read_session_frames(files, [&](std::size_t k, const capture::SessionFrame& frame) {
    if (mean.data.empty()) mean = ImageF(frame.radiance.width, frame.radiance.height, 3);
    if (frame.radiance.width != mean.width || frame.radiance.height != mean.height)
      throw Error(files[k].string() + ": frame is " + std::to_string(frame.radiance.width) + " x " +
                  std::to_string(frame.radiance.height) + ", the session's first " + std::to_string(mean.width) +
                  " x " + std::to_string(mean.height) + " (frames differ in size)");
    for (std::size_t i = 0; i < mean.data.size(); ++i) mean.data[i] += frame.radiance.data[i];
  });
  for (float& v : mean.data) v /= float(files.size());
  return mean;
}

ChartPose register_chart(const capture::Rig& rig, const charts::InkChart& chart, const ImageF& image,
                         const std::string& where) {
  const capture::CameraModel& cam = rig.camera;
  if (image.width != cam.width || image.height != cam.height)
    throw Error(where + ": the image is " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                ", the rig's camera " + std::to_string(cam.width) + " x " + std::to_string(cam.height));
  ChartPose pose;
  pose.detection = charts::detect_chart(image, chart, where);
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> pixels;
  for (std::size_t k = 0; k < pose.detection.corners_mm.size(); ++k) {
    object.emplace_back(pose.detection.corners_mm[k].x(), pose.detection.corners_mm[k].y(), 0.0);
    // OpenCV's pixel centres are at integers.
    pixels.emplace_back(pose.detection.corners_px[k].x() - 0.5, pose.detection.corners_px[k].y() - 0.5);
  }
  const cv::Matx33d k(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  const cv::Vec<double, 5> dist(cam.distortion[0], cam.distortion[1], cam.distortion[2], cam.distortion[3],
                                cam.distortion[4]);
  cv::Vec3d rvec, tvec;
  if (!cv::solvePnP(object, pixels, k, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE))
    throw Error(where + ": the chart's pose could not be solved from its fiducials");
  cv::solvePnPRefineLM(object, pixels, k, dist, rvec, tvec);
  std::vector<cv::Point2d> reprojected;
  cv::projectPoints(object, rvec, tvec, k, dist, reprojected);
  double sum = 0.0;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    const cv::Point2d d = reprojected[i] - pixels[i];
    sum += d.dot(d);
  }
  pose.reprojection_rms_px = std::sqrt(sum / double(pixels.size()));
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  for (int i = 0; i < 3; ++i) {
    pose.chart_to_camera_translation[i] = tvec[i];
    for (int j = 0; j < 3; ++j) pose.chart_to_camera_rotation(i, j) = r(i, j);
  }
  // world <- camera <- chart, with the rig's X_cam = R_rig X_world + t_rig.
  const Mat3 rig_rt = rig.pose.rotation.transpose();
  pose.chart_to_world_rotation = rig_rt * pose.chart_to_camera_rotation;
  pose.chart_to_world_translation = rig_rt * (pose.chart_to_camera_translation - rig.pose.translation);
  return pose;
}

}  // namespace biscale::reconstruct
