#pragma once
// The Aravis camera backend: GenICam cameras over GigE Vision and USB3 Vision
// (aravis-0.8). Open by id, pixel format (Mono8/Mono16/Bayer*8/RGB8, Bayer
// demosaiced with OpenCV), exposure, gain, region of interest, software or
// hardware trigger; frames with timeouts, retries of incomplete frames, and
// errors that name the camera.
//
// Device discovery broadcasts on every network interface: configure the
// interfaces first (tests enable only Aravis's in-process Fake interface).
#include <memory>
#include <string>
#include <vector>

#include "biscale/capture/devices.hpp"

namespace biscale::capture {

struct AravisInterfaces {
  bool gige = true, usb3 = true, fake = false;
  /// "gige,usb3,fake" in any combination; throws biscale::Error otherwise.
  static AravisInterfaces parse(const std::string& list);
};

/// Enables exactly these interfaces; call before anything enumerates devices.
void configure_aravis_interfaces(const AravisInterfaces& interfaces);

/// The cameras on the enabled interfaces (ids as --camera takes them).
std::vector<CameraListing> list_aravis_cameras();

struct AravisOptions {
  std::string id;                                           ///< e.g. "Fake_1", "Basler-21234567"
  std::string pixel_format;                                 ///< empty: as the camera is set
  int roi_x = 0, roi_y = 0, roi_width = 0, roi_height = 0;  ///< width 0: the full sensor
  double gain = -1.0;                                       ///< negative: as the camera is set
  bool hardware_trigger = false;  ///< wait for TriggerSource `trigger_source` instead of a software trigger
  std::string trigger_source = "Line1";
  double frame_rate_hz = 0.0;  ///< acquisition frame rate to set; 0: as the camera is set
  double timeout_s = 2.0;      ///< per frame
  int retries = 2;             ///< of a frame that arrives incomplete (missing packets)
  int buffers = 4;
  /// Throws biscale::Error naming the field: an empty id, a negative region
  /// offset or size, a non-finite gain, a negative or non-finite frame rate,
  /// a timeout that is not positive and finite, negative retries, fewer than
  /// two buffers, an empty trigger source with a hardware trigger.
  void validate() const;
};

class AravisCamera : public Camera {
 public:
  /// capture() returns the first frame begun after the call (by the host
  /// timestamp of its first packet), so that it was exposed with the settings
  /// made before it; earlier frames go back to the pool unread. A frame that
  /// does not come is triggered again (`retries` times), then
  /// the camera is opened anew once, with its settings, before capture()
  /// throws. Throws biscale::Error for an unknown id (listing the cameras found), an
  /// unsupported pixel format (listing the camera's) or a failing setting.
  explicit AravisCamera(AravisOptions options);
  ~AravisCamera() override;
  AravisCamera(const AravisCamera&) = delete;
  AravisCamera& operator=(const AravisCamera&) = delete;

  std::string id() const override { return "aravis:" + options_.id; }
  nlohmann::json settings() const override;
  void set_exposure(double seconds) override;
  RawFrame capture() override;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  void open();       // find the camera, apply the options, start acquisition
  bool reconnect();  // open again after a disconnect; false when it is still gone
  struct Handles;
  std::unique_ptr<Handles> h_;
  AravisOptions options_;
  double exposure_s_ = 0.0;  // the last one set, restored on reconnection
  int width_ = 0, height_ = 0;
  std::string format_;
};

}  // namespace biscale::capture
