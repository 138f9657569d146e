#include "biscale/capture/aravis_camera.hpp"

#include <arv.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "biscale/core/error.hpp"

namespace biscale::capture {
namespace {

// Takes a GError's message and frees it.
std::string take(GError*& e) {
  std::string m = e ? e->message : "unknown error";
  g_clear_error(&e);
  return m;
}

double now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

// The next buffer whose frame began after `since_ns` (host time, as
// g_get_real_time), or null at the deadline. Earlier frames (a free-running
// camera, Aravis's Fake one included, or an earlier trigger's frame still in
// flight) were exposed with earlier settings and go back to the pool. A
// buffer without a host timestamp is taken as it comes.
ArvBuffer* pop_frame_begun_after(ArvStream* stream, gint64 since_ns, double timeout_s) {
  const gint64 deadline_us = g_get_monotonic_time() + gint64(timeout_s * 1e6);
  for (;;) {
    const gint64 left_us = deadline_us - g_get_monotonic_time();
    if (left_us <= 0) return nullptr;
    ArvBuffer* b = arv_stream_timeout_pop_buffer(stream, guint64(left_us));
    if (!b) return nullptr;
    const guint64 begun = arv_buffer_get_system_timestamp(b);
    if (begun == 0 || gint64(begun) >= since_ns) return b;
    arv_stream_push_buffer(stream, b);
  }
}

}  // namespace

AravisInterfaces AravisInterfaces::parse(const std::string& list) {
  AravisInterfaces a{false, false, false};
  std::stringstream s(list);
  std::string item;
  while (std::getline(s, item, ',')) {
    if (item == "gige")
      a.gige = true;
    else if (item == "usb3")
      a.usb3 = true;
    else if (item == "fake")
      a.fake = true;
    else
      throw Error("Aravis interfaces: unknown '" + item + "' (known: gige, usb3, fake)");
  }
  return a;
}

void configure_aravis_interfaces(const AravisInterfaces& i) {
  const auto set = [](const char* name, bool on) { on ? arv_enable_interface(name) : arv_disable_interface(name); };
  set("GigEVision", i.gige);
  set("USB3Vision", i.usb3);
  set("Fake", i.fake);
}

std::vector<CameraListing> list_aravis_cameras() {
  arv_update_device_list();
  std::vector<CameraListing> out;
  for (unsigned k = 0; k < arv_get_n_devices(); ++k) {
    const char* id = arv_get_device_id(k);
    const char* vendor = arv_get_device_vendor(k);
    const char* model = arv_get_device_model(k);
    out.push_back({std::string("aravis:") + (id ? id : "?"),
                   std::string(vendor ? vendor : "") + " " + (model ? model : "") + " (" +
                       (arv_get_device_protocol(k) ? arv_get_device_protocol(k) : "?") + ")"});
  }
  return out;
}

struct AravisCamera::Handles {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  ~Handles() {
    if (camera && stream) arv_camera_stop_acquisition(camera, nullptr);
    if (stream) g_object_unref(stream);
    if (camera) g_object_unref(camera);
  }
};

void AravisOptions::validate() const {
  const auto fail = [](const std::string& what) { throw Error("AravisOptions: " + what); };
  if (id.empty()) fail("id is empty (see 'biscale cameras')");
  if (roi_x < 0 || roi_y < 0 || roi_width < 0 || roi_height < 0)
    fail("the region of interest must not be negative, not " + std::to_string(roi_x) + ", " + std::to_string(roi_y) +
         ", " + std::to_string(roi_width) + " x " + std::to_string(roi_height));
  if (!std::isfinite(gain)) fail("gain must be finite (negative: as the camera is set)");
  if (!(frame_rate_hz >= 0.0 && std::isfinite(frame_rate_hz)))
    fail("frame_rate_hz must be 0 (as the camera is set) or positive, not " + std::to_string(frame_rate_hz));
  if (!(timeout_s > 0.0 && std::isfinite(timeout_s)))
    fail("timeout_s must be positive and finite, not " + std::to_string(timeout_s));
  if (retries < 0) fail("retries must not be negative, not " + std::to_string(retries));
  if (buffers < 2) fail("buffers must be at least 2, not " + std::to_string(buffers));
  if (hardware_trigger && trigger_source.empty()) fail("a hardware trigger needs a trigger_source, e.g. Line1");
}

AravisCamera::AravisCamera(AravisOptions options) : options_(std::move(options)) {
  options_.validate();
  open();
}

void AravisCamera::open() {
  h_ = std::make_unique<Handles>();
  const std::string where = "aravis:" + options_.id;
  GError* e = nullptr;
  h_->camera = arv_camera_new(options_.id.c_str(), &e);
  if (!h_->camera) {
    g_clear_error(&e);
    std::string found;
    for (const auto& c : list_aravis_cameras()) found += (found.empty() ? "" : ", ") + c.id;
    throw Error(where + ": no such camera on the enabled interfaces (found: " + (found.empty() ? "none" : found) + ")");
  }
  ArvCamera* cam = h_->camera;
  if (!options_.pixel_format.empty()) {
    guint n = 0;
    const char** formats = arv_camera_dup_available_pixel_formats_as_strings(cam, &n, &e);
    std::string list;
    bool ok = false;
    for (guint k = 0; k < n; ++k) {
      list += (k ? ", " : "") + std::string(formats[k]);
      ok = ok || options_.pixel_format == formats[k];
    }
    g_free(formats);
    g_clear_error(&e);
    if (!ok) throw Error(where + ": pixel format " + options_.pixel_format + " is not offered; the camera has " + list);
    arv_camera_set_pixel_format_from_string(cam, options_.pixel_format.c_str(), &e);
    if (e) throw Error(where + ": cannot set pixel format " + options_.pixel_format + ": " + take(e));
  }
  format_ = arv_camera_get_pixel_format_as_string(cam, &e) ? arv_camera_get_pixel_format_as_string(cam, &e) : "";
  g_clear_error(&e);
  const bool known = format_ == "Mono8" || format_ == "Mono16" || format_ == "RGB8" || format_.rfind("Bayer", 0) == 0;
  if (!known || (format_.rfind("Bayer", 0) == 0 && (format_.size() != 8 || format_.back() != '8')))
    throw Error(where + ": pixel format " + format_ + " is not supported (Mono8, Mono16, RGB8, Bayer**8)");
  if (options_.roi_width > 0) {
    arv_camera_set_region(cam, options_.roi_x, options_.roi_y, options_.roi_width, options_.roi_height, &e);
    if (e) throw Error(where + ": cannot set the region of interest: " + take(e));
  }
  gint x = 0, y = 0;
  arv_camera_get_region(cam, &x, &y, &width_, &height_, &e);
  if (e) throw Error(where + ": cannot read the region of interest: " + take(e));
  if (options_.gain >= 0.0) {
    arv_camera_set_gain(cam, options_.gain, &e);
    if (e) throw Error(where + ": cannot set gain " + std::to_string(options_.gain) + ": " + take(e));
  }
  arv_camera_set_acquisition_mode(cam, ARV_ACQUISITION_MODE_CONTINUOUS, &e);
  g_clear_error(&e);
  if (options_.hardware_trigger)
    arv_camera_set_trigger(cam, options_.trigger_source.c_str(), &e);
  else
    arv_camera_set_trigger(cam, "Software", &e);
  if (e) throw Error(where + ": cannot set the trigger: " + take(e));
  if (options_.frame_rate_hz > 0.0) {
    arv_camera_set_frame_rate(cam, options_.frame_rate_hz, &e);
    if (e) throw Error(where + ": cannot set frame rate " + std::to_string(options_.frame_rate_hz) + " Hz: " + take(e));
  }
  h_->stream = arv_camera_create_stream(cam, nullptr, nullptr, &e);
  if (!h_->stream) throw Error(where + ": cannot open a stream: " + take(e));
  const guint payload = arv_camera_get_payload(cam, &e);
  if (e) throw Error(where + ": cannot read the payload size: " + take(e));
  for (int k = 0; k < options_.buffers; ++k) arv_stream_push_buffer(h_->stream, arv_buffer_new(payload, nullptr));
  arv_camera_start_acquisition(cam, &e);
  if (e) throw Error(where + ": cannot start acquisition: " + take(e));
}

AravisCamera::~AravisCamera() = default;

nlohmann::json AravisCamera::settings() const {
  GError* e = nullptr;
  ArvCamera* cam = h_->camera;
  const char* vendor = arv_camera_get_vendor_name(cam, &e);
  g_clear_error(&e);
  const char* model = arv_camera_get_model_name(cam, &e);
  g_clear_error(&e);
  const char* serial = arv_camera_get_device_serial_number(cam, &e);
  g_clear_error(&e);
  const double exposure = arv_camera_get_exposure_time(cam, &e) * 1e-6;
  g_clear_error(&e);
  const double gain = arv_camera_get_gain(cam, &e);
  g_clear_error(&e);
  return {{"backend", "aravis"},
          {"vendor", vendor ? vendor : ""},
          {"model", model ? model : ""},
          {"serial", serial ? serial : ""},
          {"pixel_format", format_},
          {"width", width_},
          {"height", height_},
          {"exposure_s", exposure},
          {"gain", gain},
          {"trigger", options_.hardware_trigger ? options_.trigger_source : "Software"}};
}

void AravisCamera::set_exposure(double seconds) {
  GError* e = nullptr;
  arv_camera_set_exposure_time(h_->camera, seconds * 1e6, &e);
  if (e) throw Error(id() + ": cannot set exposure " + std::to_string(seconds) + " s: " + take(e));
  exposure_s_ = seconds;
}

bool AravisCamera::reconnect() {
  h_.reset();  // drops the stream and the lost device
  try {
    open();
    if (exposure_s_ > 0.0) set_exposure(exposure_s_);
    return true;
  } catch (const Error&) {
    return false;
  }
}

RawFrame AravisCamera::capture() {
  GError* e = nullptr;
  // Only a frame begun after this call reflects the settings made before it.
  const gint64 called_ns = g_get_real_time() * 1000;
  for (int attempt = 0;; ++attempt) {
    if (!options_.hardware_trigger) {
      arv_camera_software_trigger(h_->camera, &e);
      if (e) throw Error(id() + ": software trigger failed: " + take(e));
    }
    ArvBuffer* b = pop_frame_begun_after(h_->stream, called_ns, options_.timeout_s);
    if (!b) {
      // A lost trigger or a stalled link: trigger again; then, once, open
      // the camera anew (it may have been unplugged or power-cycled).
      if (!options_.hardware_trigger && attempt < options_.retries) continue;
      if (!options_.hardware_trigger && attempt == options_.retries && reconnect()) continue;
      throw Error(id() + ": no frame within " + std::to_string(options_.timeout_s) + " s" +
                  (options_.hardware_trigger ? " (is the trigger on " + options_.trigger_source + " wired?)"
                                             : " after " + std::to_string(attempt + 1) +
                                                   " triggers and a reconnection attempt (disconnected?)"));
    }
    const ArvBufferStatus status = arv_buffer_get_status(b);
    if (status != ARV_BUFFER_STATUS_SUCCESS) {
      arv_stream_push_buffer(h_->stream, b);
      if (attempt < options_.retries) continue;
      throw Error(id() + ": " + std::to_string(attempt + 1) + " frames in a row arrived incomplete (status " +
                  std::to_string(int(status)) + "; missing packets: check the network and packet size)");
    }
    std::size_t size = 0;
    const auto* data = static_cast<const std::uint8_t*>(arv_buffer_get_data(b, &size));
    const int w = arv_buffer_get_image_width(b), hgt = arv_buffer_get_image_height(b);
    RawFrame f;
    f.timestamp_s = now_s();
    f.exposure_s = arv_camera_get_exposure_time(h_->camera, &e) * 1e-6;
    g_clear_error(&e);
    f.pixels = Image<std::uint16_t>(w, hgt, 3);
    if (format_ == "Mono16") {
      f.bit_depth = 16;
      for (std::size_t k = 0; k < std::size_t(w) * hgt; ++k) {
        std::uint16_t v;
        std::memcpy(&v, data + 2 * k, 2);
        for (int c = 0; c < 3; ++c) f.pixels.data[3 * k + c] = v;
      }
    } else {
      f.bit_depth = 8;
      cv::Mat rgb;
      if (format_ == "RGB8") {
        rgb = cv::Mat(hgt, w, CV_8UC3, const_cast<std::uint8_t*>(data)).clone();
      } else {
        const cv::Mat raw(hgt, w, CV_8UC1, const_cast<std::uint8_t*>(data));
        // OpenCV names Bayer patterns by the second row's first two pixels.
        const int code = format_ == "Mono8"      ? cv::COLOR_GRAY2RGB
                         : format_ == "BayerRG8" ? cv::COLOR_BayerBG2RGB
                         : format_ == "BayerBG8" ? cv::COLOR_BayerRG2RGB
                         : format_ == "BayerGR8" ? cv::COLOR_BayerGB2RGB
                                                 : cv::COLOR_BayerGR2RGB;
        cv::cvtColor(raw, rgb, code);
      }
      for (int y = 0; y < hgt; ++y)
        for (int x = 0; x < 3 * w; ++x) f.pixels.data[std::size_t(y) * 3 * w + x] = rgb.ptr<std::uint8_t>(y)[x];
    }
    arv_stream_push_buffer(h_->stream, b);
    return f;
  }
}

}  // namespace biscale::capture
