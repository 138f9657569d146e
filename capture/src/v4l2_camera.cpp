#include "biscale/capture/v4l2_camera.hpp"

#include <fcntl.h>
#include <libv4l2.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "biscale/core/error.hpp"

namespace biscale::capture {
namespace {

class Libv4l2Io : public V4l2Io {
 public:
  int open(const std::string& path) override { return v4l2_open(path.c_str(), O_RDWR | O_NONBLOCK, 0); }
  int close(int fd) override { return v4l2_close(fd); }
  int ioctl(int fd, unsigned long request, void* arg) override {
    int r;
    do r = v4l2_ioctl(fd, request, arg);
    while (r == -1 && errno == EINTR);
    return r;
  }
  void* mmap(std::size_t length, int fd, std::int64_t offset) override {
    void* p = v4l2_mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
    return p == MAP_FAILED ? nullptr : p;
  }
  int munmap(void* address, std::size_t length) override { return v4l2_munmap(address, length); }
  int wait_readable(int fd, double timeout_s) override {
    pollfd p{fd, POLLIN, 0};
    int r;
    do r = ::poll(&p, 1, int(std::ceil(timeout_s * 1000)));
    while (r == -1 && errno == EINTR);
    return r;
  }
};

std::string fourcc(std::uint32_t f) {
  std::string s(4, ' ');
  for (int k = 0; k < 4; ++k) s[std::size_t(k)] = char((f >> (8 * k)) & 0xff);
  return s;
}

double now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

// CLOCK_MONOTONIC, the clock of V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC, in microseconds.
std::int64_t monotonic_us() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return std::int64_t(t.tv_sec) * 1000000 + t.tv_nsec / 1000;
}

// Whether buffer b's frame began at or after `since_us` (monotonic_us).
bool begun_after(const v4l2_buffer& b, std::int64_t since_us, double exposure_s) {
  // Timestamps on another clock cannot be compared: such a frame is taken.
  if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) != V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) return true;
  std::int64_t begun_us = std::int64_t(b.timestamp.tv_sec) * 1000000 + b.timestamp.tv_usec;
  // An end-of-frame timestamp (the default source) follows the exposure.
  if ((b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_EOF)
    begun_us -= std::int64_t(exposure_s * 1e6);
  return begun_us >= since_us;
}

}  // namespace

std::unique_ptr<V4l2Io> libv4l2_io() { return std::make_unique<Libv4l2Io>(); }

std::vector<CameraListing> list_v4l2_cameras(V4l2Io& io, const std::string& dir) {
  std::vector<std::string> paths;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.path().filename().string().rfind("video", 0) == 0) paths.push_back(e.path().string());
  std::sort(paths.begin(), paths.end());
  std::vector<CameraListing> out;
  for (const std::string& p : paths) {
    const int fd = io.open(p);
    if (fd < 0) continue;
    v4l2_capability cap{};
    if (io.ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
      const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
      if (caps & V4L2_CAP_VIDEO_CAPTURE)
        out.push_back({"v4l2:" + p, std::string(reinterpret_cast<const char*>(cap.card)) + " (" +
                                        reinterpret_cast<const char*>(cap.driver) + ")"});
    }
    io.close(fd);
  }
  return out;
}

void V4l2Camera::fail(const std::string& what) const {
  throw Error(options_.device + ": " + what + (errno ? std::string(" (") + std::strerror(errno) + ")" : ""));
}

V4l2Camera::V4l2Camera(std::shared_ptr<V4l2Io> io, V4l2Options options)
    : io_(std::move(io)), options_(std::move(options)) {
  if (options_.buffers < 2 || options_.buffers > 32) throw Error("v4l2: buffers must be 2 to 32");
  errno = 0;
  fd_ = io_->open(options_.device);
  if (fd_ < 0) fail("cannot open the video device");
  try {
    v4l2_capability cap{};
    if (io_->ioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) fail("not a V4L2 device (VIDIOC_QUERYCAP failed)");
    const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    card_ = reinterpret_cast<const char*>(cap.card);
    driver_ = reinterpret_cast<const char*>(cap.driver);
    errno = 0;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) fail("'" + card_ + "' is not a video capture device");
    if (!(caps & V4L2_CAP_STREAMING)) fail("'" + card_ + "' cannot stream (no V4L2_CAP_STREAMING)");
    // The first format biscale converts, in order of preference.
    std::vector<std::uint32_t> offered;
    for (std::uint32_t index = 0;; ++index) {
      v4l2_fmtdesc d{};
      d.index = index;
      d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (io_->ioctl(fd_, VIDIOC_ENUM_FMT, &d) < 0) break;
      offered.push_back(d.pixelformat);
    }
    errno = 0;
    for (std::uint32_t want : {V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_GREY})
      if (std::find(offered.begin(), offered.end(), want) != offered.end()) {
        format_ = want;
        break;
      }
    if (!format_) {
      std::string list;
      for (auto f : offered) list += (list.empty() ? "" : ", ") + fourcc(f);
      fail("offers no format biscale converts (RGB3, YUYV, GREY); it has: " + (list.empty() ? "none" : list));
    }
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = std::uint32_t(options_.width);
    fmt.fmt.pix.height = std::uint32_t(options_.height);
    fmt.fmt.pix.pixelformat = format_;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (io_->ioctl(fd_, VIDIOC_S_FMT, &fmt) < 0) fail("rejected the format " + fourcc(format_));
    if (io_->ioctl(fd_, VIDIOC_G_FMT, &fmt) < 0) fail("VIDIOC_G_FMT failed");
    errno = 0;
    if (fmt.fmt.pix.pixelformat != format_) fail("switched the format to " + fourcc(fmt.fmt.pix.pixelformat));
    width_ = int(fmt.fmt.pix.width);
    height_ = int(fmt.fmt.pix.height);
    const int bpp = format_ == V4L2_PIX_FMT_RGB24 ? 3 : format_ == V4L2_PIX_FMT_YUYV ? 2 : 1;
    stride_ = std::max(int(fmt.fmt.pix.bytesperline), width_ * bpp);
    v4l2_requestbuffers req{};
    req.count = std::uint32_t(options_.buffers);
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (io_->ioctl(fd_, VIDIOC_REQBUFS, &req) < 0) fail("cannot allocate streaming buffers (VIDIOC_REQBUFS)");
    errno = 0;
    if (req.count < 2) fail("granted only " + std::to_string(req.count) + " buffer(s)");
    for (std::uint32_t k = 0; k < req.count; ++k) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      b.index = k;
      if (io_->ioctl(fd_, VIDIOC_QUERYBUF, &b) < 0) fail("VIDIOC_QUERYBUF failed");
      void* p = io_->mmap(b.length, fd_, b.m.offset);
      if (!p) fail("cannot map buffer " + std::to_string(k));
      buffers_.push_back({p, b.length});
      if (io_->ioctl(fd_, VIDIOC_QBUF, &b) < 0) fail("VIDIOC_QBUF failed");
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (io_->ioctl(fd_, VIDIOC_STREAMON, &type) < 0) fail("cannot start streaming (VIDIOC_STREAMON)");
    streaming_ = true;
  } catch (...) {
    for (const Buffer& b : buffers_) io_->munmap(b.data, b.length);
    io_->close(fd_);
    throw;
  }
}

V4l2Camera::~V4l2Camera() {
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    io_->ioctl(fd_, VIDIOC_STREAMOFF, &type);
  }
  for (const Buffer& b : buffers_) io_->munmap(b.data, b.length);
  v4l2_requestbuffers req{};  // release the driver's buffers
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  io_->ioctl(fd_, VIDIOC_REQBUFS, &req);
  io_->close(fd_);
}

nlohmann::json V4l2Camera::settings() const {
  return {{"backend", "v4l2"},         {"device", options_.device}, {"card", card_},
          {"driver", driver_},         {"width", width_},           {"height", height_},
          {"format", fourcc(format_)}, {"exposure_s", exposure_s_}};
}

void V4l2Camera::set_exposure(double seconds) {
  errno = 0;
  v4l2_queryctrl q{};
  q.id = V4L2_CID_EXPOSURE_ABSOLUTE;
  if (io_->ioctl(fd_, VIDIOC_QUERYCTRL, &q) < 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED))
    fail("has no absolute exposure control; set the exposure on the device and use a single-exposure rig");
  v4l2_control manual{V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL};
  io_->ioctl(fd_, VIDIOC_S_CTRL, &manual);  // not every device has auto exposure
  const int units = std::clamp(int(std::lround(seconds * 1e4)), q.minimum, q.maximum);
  v4l2_control c{V4L2_CID_EXPOSURE_ABSOLUTE, units};
  errno = 0;
  if (io_->ioctl(fd_, VIDIOC_S_CTRL, &c) < 0) fail("rejected exposure " + std::to_string(seconds) + " s");
  exposure_s_ = units * 1e-4;
}

void V4l2Camera::set_gain(int gain) {
  errno = 0;
  v4l2_queryctrl q{};
  q.id = V4L2_CID_GAIN;
  if (io_->ioctl(fd_, VIDIOC_QUERYCTRL, &q) < 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) fail("has no gain control");
  v4l2_control c{V4L2_CID_GAIN, std::clamp(gain, q.minimum, q.maximum)};
  if (io_->ioctl(fd_, VIDIOC_S_CTRL, &c) < 0) fail("rejected gain " + std::to_string(gain));
}

RawFrame V4l2Camera::capture() {
  // A streaming camera keeps filling its buffers: those filled before this
  // call were exposed before the settings (and the light) of this frame.
  // They go back to the driver until one begun after the call arrives.
  const std::int64_t called_us = monotonic_us();
  const std::int64_t deadline_us = called_us + std::int64_t(options_.timeout_s * 1e6);
  v4l2_buffer b{};
  for (;;) {
    errno = 0;
    const int ready = io_->wait_readable(fd_, double(std::max<std::int64_t>(0, deadline_us - monotonic_us())) * 1e-6);
    if (ready == 0) {
      errno = 0;
      fail("no frame within " + std::to_string(options_.timeout_s) + " s");
    }
    if (ready < 0) fail("waiting for a frame failed");
    b = v4l2_buffer{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (io_->ioctl(fd_, VIDIOC_DQBUF, &b) < 0) fail("dequeuing a frame failed (VIDIOC_DQBUF)");
    if (b.index >= buffers_.size()) fail("returned an unknown buffer " + std::to_string(b.index));
    if (begun_after(b, called_us, exposure_s_)) break;
    if (io_->ioctl(fd_, VIDIOC_QBUF, &b) < 0) fail("requeuing a buffer failed (VIDIOC_QBUF)");
  }
  sequence_ = b.sequence;
  const auto* data = static_cast<const std::uint8_t*>(buffers_[b.index].data);
  RawFrame f;
  f.bit_depth = 8;
  f.exposure_s = exposure_s_;
  f.timestamp_s = now_s();
  f.pixels = Image<std::uint16_t>(width_, height_, 3);
  cv::Mat rgb;
  const cv::Mat raw(height_, width_,
                    format_ == V4L2_PIX_FMT_RGB24  ? CV_8UC3
                    : format_ == V4L2_PIX_FMT_YUYV ? CV_8UC2
                                                   : CV_8UC1,
                    const_cast<std::uint8_t*>(data), std::size_t(stride_));
  if (format_ == V4L2_PIX_FMT_RGB24)
    rgb = raw;
  else if (format_ == V4L2_PIX_FMT_YUYV)
    cv::cvtColor(raw, rgb, cv::COLOR_YUV2RGB_YUYV);
  else
    cv::cvtColor(raw, rgb, cv::COLOR_GRAY2RGB);
  for (int y = 0; y < height_; ++y) {
    const std::uint8_t* row = rgb.ptr<std::uint8_t>(y);
    for (int x = 0; x < 3 * width_; ++x) f.pixels.data[std::size_t(y) * 3 * width_ + x] = row[x];
  }
  if (io_->ioctl(fd_, VIDIOC_QBUF, &b) < 0) fail("requeuing a buffer failed (VIDIOC_QBUF)");
  return f;
}

}  // namespace biscale::capture
