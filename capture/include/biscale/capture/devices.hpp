#pragma once
// The device interfaces every capture backend implements: real cameras and
// stages (Aravis, V4L2, motion controllers) and the virtual lab alike.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "biscale/core/geometry.hpp"
#include "biscale/core/image_io.hpp"

namespace biscale::capture {

/// One exposure as the sensor delivered it: RGB raw values in
/// [0, 2^bit_depth - 1], before any response linearization.
struct RawFrame {
  Image<std::uint16_t> pixels;  ///< 3 channels
  int bit_depth = 12;
  double exposure_s = 0.0;   ///< as actually applied by the camera
  double timestamp_s = 0.0;  ///< seconds since the Unix epoch
  double max_value() const { return double((1u << bit_depth) - 1u); }
};

/// A camera found by a backend's enumeration.
struct CameraListing {
  std::string id;           ///< what --camera takes, e.g. "v4l2:/dev/video0"
  std::string description;  ///< card and driver
};

class Camera {
 public:
  virtual ~Camera() = default;
  /// e.g. "virtual" or "aravis:Basler-12345"
  virtual std::string id() const = 0;
  /// The camera's actual settings, recorded in the session manifest.
  virtual nlohmann::json settings() const = 0;
  virtual void set_exposure(double seconds) = 0;
  /// Throws biscale::Error on a device failure (timeouts, disconnects).
  virtual RawFrame capture() = 0;
};

class LightStage {
 public:
  virtual ~LightStage() = default;
  virtual std::string id() const = 0;
  /// Moves the light to step `step` of the trajectory, at `position_mm`;
  /// returns when it is there. Throws biscale::Error on failure.
  virtual void move_to(std::size_t step, const Vec3& position_mm) = 0;
};

}  // namespace biscale::capture
