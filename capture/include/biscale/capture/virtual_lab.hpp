#pragma once
// The virtual lab: a camera and a light stage that render what a real rig
// would record of a printed chart, for testing the pipeline end to end
// against a known ground truth.
//
// The radiance of the scene is linear_light.hpp's forward model.
//
// The camera then applies: exposure, vignetting, photon shot noise and read
// noise (in electrons), saturation at the full well, the camera response and
// quantization to the rig's bit depth; the image is seen through the rig's
// lens distortion; the chart lies slightly misplaced (a hidden random shift
// and rotation in the sample plane).
#include <atomic>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "biscale/capture/devices.hpp"
#include "biscale/capture/hdr.hpp"
#include "biscale/capture/linear_light.hpp"
#include "biscale/capture/rig.hpp"
#include "biscale/capture/virtual_inks.hpp"
#include "biscale/charts/ink_chart.hpp"

namespace biscale::capture {

/// The `virtual` section of rig.json.
struct VirtualLabSettings {
  std::filesystem::path inks;  ///< virtual ink set, relative to the rig file
  double sensitivity = 1.0;    ///< full-scale fraction per unit radiance and second
  double full_well_e = 20000.0;
  double read_noise_e = 5.0;
  double max_offset_mm = 0.5;  ///< hidden chart misplacement bounds
  double max_rotation_rad = 0.005;
  Rgb background = Rgb::Constant(0.02);  ///< Lambertian albedo around the chart
  int nodes_per_side = 8;                ///< quadrature nodes on each side of the highlight

  static VirtualLabSettings from_json(const nlohmann::json& j, const std::filesystem::path& rig_dir,
                                      const std::string& where);
};

/// The virtual camera's sensor: exposure, vignetting, shot and read noise,
/// full-well saturation, the camera response and quantization.
class VirtualSensor {
 public:
  VirtualSensor(const CameraModel& camera, const CameraResponse& response, const VirtualLabSettings& settings,
                std::uint64_t seed);
  /// The raw frame of a radiance image (camera size, 3 channels); the noise is
  /// a function of (seed, key) only, so a frame can be re-taken identically.
  RawFrame expose(const ImageF& radiance, double exposure_s, std::uint64_t key) const;

 private:
  CameraModel camera_;
  VirtualLabSettings settings_;
  std::uint64_t seed_;
  std::vector<float> vignetting_;
  std::array<std::vector<double>, 3> forward_response_;  ///< sensor fraction -> raw fraction
};

class VirtualLab {
 public:
  VirtualLab(const Rig& rig, const CameraResponse& response, const charts::InkChart& chart, const VirtualInkSet& inks,
             const VirtualLabSettings& settings, std::uint64_t seed);

  /// Scene radiance at every camera pixel (3 channels) with the light at
  /// `position_mm`. Parallel over rows; independent of the thread count.
  ImageF render_radiance(const Vec3& position_mm) const;
  RawFrame expose(const ImageF& radiance, double exposure_s, std::uint64_t key) const {
    return sensor_.expose(radiance, exposure_s, key);
  }

  /// The hidden truth, for tests and the session's virtual_truth.json.
  nlohmann::json truth() const;
  /// Chart-millimetre point seen by the centre of camera pixel (x, y), if it
  /// hits the sample plane.
  Eigen::Vector2d chart_point(int x, int y) const;

  const Rig& rig() const { return rig_; }

 private:
  Rig rig_;
  VirtualLabSettings settings_;
  VirtualSensor sensor_;
  Eigen::Vector2d offset_mm_;
  double rotation_rad_;
  std::vector<VirtualInkBrdf> brdfs_;  ///< distinct ink combinations seen
  std::vector<Vec3> points_;           ///< world point per pixel
  std::vector<Vec3> views_;            ///< wo per pixel
  std::vector<Eigen::Vector2d> chart_points_;
  std::vector<int> brdf_index_;  ///< -1: background, -2: the ray misses the plane
};

/// The virtual backends share one lab: the stage sets the light position, the
/// camera renders (once per position) and exposes.
class VirtualCamera : public Camera {
 public:
  explicit VirtualCamera(std::shared_ptr<const VirtualLab> lab);
  std::string id() const override { return "virtual"; }
  nlohmann::json settings() const override;
  void set_exposure(double seconds) override { exposure_s_ = seconds; }
  RawFrame capture() override;
  void on_move(std::size_t step, const Vec3& position_mm);

 private:
  std::shared_ptr<const VirtualLab> lab_;
  double exposure_s_ = 0.01;
  std::size_t step_ = 0;
  Vec3 position_ = Vec3::Zero();
  bool have_radiance_ = false;
  ImageF radiance_;
  int shots_at_step_ = 0;
};

class VirtualLightStage : public LightStage {
 public:
  explicit VirtualLightStage(VirtualCamera& camera) : camera_(camera) {}
  std::string id() const override { return "virtual"; }
  void move_to(std::size_t step, const Vec3& position_mm) override { camera_.on_move(step, position_mm); }

 private:
  VirtualCamera& camera_;
};

/// A rig's virtual backends, ready to capture `chart`: the response and the
/// settings the rig names, the lab, and a camera and stage sharing it.
struct VirtualRig {
  CameraResponse response;
  VirtualLabSettings settings;
  std::shared_ptr<VirtualLab> lab;
  std::unique_ptr<VirtualCamera> camera;
  std::unique_ptr<VirtualLightStage> stage;
};
/// Throws biscale::Error naming `where` for a rig without a usable `virtual`
/// section or response, or an ink set that does not match the chart.
VirtualRig make_virtual_rig(const Rig& rig, const charts::InkChart& chart, std::uint64_t seed,
                            const std::string& where);

}  // namespace biscale::capture
