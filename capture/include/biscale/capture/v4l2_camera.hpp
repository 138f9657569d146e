#pragma once
// The V4L2 camera backend (webcams, USB microscopes, capture cards): device
// open, capability check, format negotiation, memory-mapped streaming,
// exposure and gain controls where the device has them, clean shutdown.
//
// Every system call goes through V4l2Io, whose production implementation is
// libv4l2 (which converts many camera formats to RGB24 through libv4lconvert);
// tests drive the backend with a fake driver behind the same seam.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "biscale/capture/devices.hpp"

namespace biscale::capture {

/// The system calls of V4L2 capture, with the kernel's conventions: -1 and
/// errno on failure.
class V4l2Io {
 public:
  virtual ~V4l2Io() = default;
  virtual int open(const std::string& path) = 0;
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* mmap(std::size_t length, int fd, std::int64_t offset) = 0;
  virtual int munmap(void* address, std::size_t length) = 0;
  /// Waits until a frame can be dequeued: 1 ready, 0 timed out, -1 error.
  virtual int wait_readable(int fd, double timeout_s) = 0;
};

/// libv4l2 (v4l2_open, v4l2_ioctl, v4l2_mmap, ...) and poll(2).
std::unique_ptr<V4l2Io> libv4l2_io();

/// The video capture devices among dir/video* (sorted); devices that do not
/// open or are not capture devices are left out.
std::vector<CameraListing> list_v4l2_cameras(V4l2Io& io, const std::string& dir = "/dev");

struct V4l2Options {
  std::string device = "/dev/video0";
  int width = 1280, height = 720;  ///< requested; the driver may adjust
  int buffers = 4;
  double timeout_s = 2.0;  ///< per frame
};

class V4l2Camera : public Camera {
 public:
  /// Opens and starts streaming. Throws biscale::Error naming the device for
  /// a missing device, one that cannot capture or stream, or one offering
  /// none of the formats biscale converts (RGB24, YUYV, GREY).
  V4l2Camera(std::shared_ptr<V4l2Io> io, V4l2Options options);
  ~V4l2Camera() override;
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  std::string id() const override { return "v4l2:" + options_.device; }
  nlohmann::json settings() const override;
  /// Through V4L2_CID_EXPOSURE_ABSOLUTE (100 us units) after switching auto
  /// exposure to manual; throws when the device has no such control.
  void set_exposure(double seconds) override;
  /// Sets V4L2_CID_GAIN; throws when the device has none.
  void set_gain(int gain);
  /// Dequeues the first frame begun after the call (8-bit RGB), requeues its
  /// buffer: frames a streaming camera filled earlier were exposed before the
  /// settings and the light of this one, and go back to the driver (judged by
  /// the driver's monotonic timestamps; frames with timestamps on another
  /// clock are taken as they come). Throws on a timeout or a dequeue error,
  /// naming the device.
  RawFrame capture() override;

  int width() const { return width_; }
  int height() const { return height_; }
  std::uint32_t pixel_format() const { return format_; }
  std::uint32_t last_sequence() const { return sequence_; }

 private:
  [[noreturn]] void fail(const std::string& what) const;
  std::shared_ptr<V4l2Io> io_;
  V4l2Options options_;
  int fd_ = -1;
  int width_ = 0, height_ = 0, stride_ = 0;
  std::uint32_t format_ = 0, sequence_ = 0;
  std::string card_, driver_;
  double exposure_s_ = 0.0;
  struct Buffer {
    void* data = nullptr;
    std::size_t length = 0;
  };
  std::vector<Buffer> buffers_;
  bool streaming_ = false;
};

}  // namespace biscale::capture
