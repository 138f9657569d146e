#pragma once
// The linear-light-source reflectometry rig (Gardner et al. 2003; paper
// Sec. 5): a camera looking at a flat sample, and a straight tube light of
// known length, diameter and radiance, parallel to the sample plane at a known
// height, moved in steps across the sample.
//
// World frame: the sample plane's, i.e. chart millimetres (origin at the
// chart image's bottom-left corner, +x right, +y up, +z out of the sample).
// Camera frame: OpenCV's (x right, y down in the image, z forward); the pose
// maps world to camera, X_cam = R X_world + t. Intrinsics and distortion
// follow OpenCV too (pixel centres at integer coordinates).
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

#include "biscale/core/geometry.hpp"

namespace biscale::capture {

struct CameraModel {
  int width = 1024, height = 1024;
  double fx = 2400.0, fy = 2400.0, cx = 511.5, cy = 511.5;
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3
  int bit_depth = 12;                  ///< of the raw values
  /// Relative illumination V(r) = 1 + v[0] r^2 + v[1] r^4, r the distance
  /// from the principal point in units of the focal length.
  std::array<double, 2> vignetting{};
  /// The inverse response: "linear", {"gamma": g} or {"file": "response.json"}
  /// (relative to the rig file).
  nlohmann::json response = "linear";
  /// How the intrinsics were found (biscale calibrate camera): target,
  /// views, reprojection_rms_px, date; null when they were typed in.
  nlohmann::json calibration = nullptr;
};

struct CameraPose {
  Mat3 rotation = Mat3::Identity();  ///< world to camera
  Vec3 translation = Vec3::Zero();   ///< mm
  Vec3 centre() const { return -rotation.transpose() * translation; }
  /// OpenCV-style pose looking from `position` at `target`, `up` pointing up
  /// in the image.
  static CameraPose look_at(const Vec3& position, const Vec3& target, const Vec3& up);
};

/// An ideal thin cylindrical emitter: an element ds seen from distance r at
/// angle a to the axis subtends d ds sin(a) / r^2 steradians.
struct LinearLight {
  double length_mm = 200.0;
  double diameter_mm = 6.0;
  Rgb radiance = Rgb::Ones();  ///< linear RGB, arbitrary but fixed units
  Vec3 axis = Vec3::UnitX();   ///< unit, parallel to the sample plane
  double height_mm = 60.0;     ///< of the axis above the sample plane
};

struct Rig {
  CameraModel camera;
  CameraPose pose;
  LinearLight light;
  std::vector<Vec3> positions;                            ///< tube centre at each step, mm (z = height)
  std::vector<double> exposures_s;                        ///< bracket taken at every step, increasing
  std::filesystem::path directory;                        ///< where rig.json lives; relative paths start here
  nlohmann::json virtual_lab = nlohmann::json::object();  ///< settings of the virtual backend

  /// Throws biscale::Error naming `where` and the field.
  void validate(const std::string& where) const;
};

/// The unit viewing ray (world frame, from the camera centre) through the
/// centre of every pixel, row-major, through the lens distortion.
std::vector<Vec3> pixel_rays(const CameraModel& camera, const CameraPose& pose);

/// rig.json (docs/formats.md, "rig").
Rig read_rig(const std::filesystem::path& path);
Rig rig_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json rig_to_json(const Rig& rig);

}  // namespace biscale::capture
