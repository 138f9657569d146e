#include "biscale/capture/open_devices.hpp"

#include <cmath>
#include <iostream>

#include "biscale/capture/v4l2_camera.hpp"
#include "biscale/core/error.hpp"

namespace biscale::capture {
namespace {

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

template <typename DeviceCamera>
std::unique_ptr<Camera> of_rig_size(std::unique_ptr<DeviceCamera> camera, const std::string& name,
                                    const CameraModel& rig_camera) {
  if (camera->width() != rig_camera.width || camera->height() != rig_camera.height)
    throw Error(name + ": the camera delivers " + std::to_string(camera->width()) + " x " +
                std::to_string(camera->height()) + ", the rig's camera is " + std::to_string(rig_camera.width) + " x " +
                std::to_string(rig_camera.height) + "; set the rig (or the camera's region of interest) to match");
  return camera;
}

}  // namespace

bool is_real_camera(const std::string& name) { return starts_with(name, "v4l2:") || starts_with(name, "aravis:"); }

void OpenCameraOptions::validate() const {
  if (!std::isfinite(gain))
    throw Error("open camera options: gain must be finite (negative: as the camera is set), not " + number_text(gain));
  if (trigger.empty()) throw Error("open camera options: trigger must be 'software' or a trigger line such as Line1");
}

std::unique_ptr<Camera> open_camera(const std::string& name, const CameraModel& rig_camera,
                                    const OpenCameraOptions& options) {
  options.validate();
  if (starts_with(name, "v4l2:"))
    return of_rig_size(
        std::make_unique<V4l2Camera>(libv4l2_io(), V4l2Options{name.substr(5), rig_camera.width, rig_camera.height}),
        name, rig_camera);
  if (!starts_with(name, "aravis:"))
    throw Error("camera '" + name + "': no such backend; real cameras are v4l2:/dev/videoN and aravis:ID");
  configure_aravis_interfaces(options.interfaces);
  AravisOptions aravis;
  aravis.id = name.substr(7);
  aravis.pixel_format = options.pixel_format;
  aravis.gain = options.gain;
  aravis.hardware_trigger = options.trigger != "software";
  if (aravis.hardware_trigger) aravis.trigger_source = options.trigger;
  return of_rig_size(std::make_unique<AravisCamera>(aravis), name, rig_camera);
}

std::unique_ptr<LightStage> open_stage(const std::string& kind, const CommandStageOptions& command,
                                       std::unique_ptr<LightStage> then) {
  if (kind == "command") return std::make_unique<CommandLightStage>(command, std::move(then));
  if (kind == "manual") return std::make_unique<ManualLightStage>(std::cin, std::cerr, std::move(then));
  throw Error("light stage '" + kind + "': no such kind; real stages are command and manual");
}

}  // namespace biscale::capture
