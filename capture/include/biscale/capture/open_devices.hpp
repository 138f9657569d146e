#pragma once
// Real devices opened by the names a user gives them (`biscale capture
// --camera`, `--stage`): the one place that knows every backend.
#include <memory>
#include <string>

#include "biscale/capture/aravis_camera.hpp"
#include "biscale/capture/devices.hpp"
#include "biscale/capture/light_stages.hpp"
#include "biscale/capture/rig.hpp"

namespace biscale::capture {

/// What opening a real camera needs beyond its name.
struct OpenCameraOptions {
  AravisInterfaces interfaces;       ///< searched for an aravis: camera
  std::string pixel_format;          ///< Aravis; empty: as the camera is set
  double gain = -1.0;                ///< Aravis; negative: as the camera is set
  std::string trigger = "software";  ///< Aravis: software, or a trigger line such as Line1
  /// Throws biscale::Error naming the field that is out of range.
  void validate() const;
};

/// Whether `name` names a real camera: v4l2:/dev/videoN or aravis:ID.
bool is_real_camera(const std::string& name);

/// The real camera `name`, checked to deliver the rig camera's size. Throws
/// biscale::Error for a name of no backend (listing them), a device that does
/// not open, or another frame size (saying what to change).
std::unique_ptr<Camera> open_camera(const std::string& name, const CameraModel& rig_camera,
                                    const OpenCameraOptions& options);

/// A real light stage in front of `then` (may be null): "command" runs
/// `command` per position (CommandLightStage), "manual" prompts on standard
/// error and waits for Enter on standard input (ManualLightStage). Throws
/// biscale::Error for another kind and for invalid command options.
std::unique_ptr<LightStage> open_stage(const std::string& kind, const CommandStageOptions& command,
                                       std::unique_ptr<LightStage> then);

}  // namespace biscale::capture
