#include <gtest/gtest.h>
#include <linux/videodev2.h>
#include <time.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>

#include "../common/test_util.hpp"
#include "biscale/capture/v4l2_camera.hpp"

namespace biscale::capture {
namespace {

// A failed system call of the fake driver: errno set, -1 returned.
int fail(int error) {
  errno = error;
  return -1;
}

// A fake V4L2 driver behind the backend's system-call seam: the capture
// ioctls with the kernel's semantics (and configurable failures), streaming
// as fast as buffers come back: a buffer is filled when it is queued while
// streaming (or at STREAMON), with the exposure of that moment and a
// monotonic start-of-exposure timestamp. Frames are YUYV grey:
// Y = 20 + sequence + exposure / 20 (exposure in 100 us units).
struct FakeDriver : V4l2Io {
  std::string path = "/dev/video7";
  std::vector<std::uint32_t> formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV};
  bool reject_format = false, has_exposure = true, stall = false;
  int dqbuf_error_at = -1;  // the frame whose dequeue fails with EIO
  int max_w = 640, max_h = 480;
  v4l2_format fmt{};
  std::vector<std::vector<std::uint8_t>> buffers;
  std::deque<std::uint32_t> queued;
  bool streaming = false, closed = false, streamoff = false;
  int unmapped = 0, delivered = 0, filled = 0, exposure = 100;
  struct Frame {
    std::uint32_t sequence = 0;
    timeval timestamp{};
  };
  std::vector<Frame> frames;  // per buffer, what it holds

  void fill(std::uint32_t index) {
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    frames[index] = {std::uint32_t(filled), {now.tv_sec, now.tv_nsec / 1000}};
    const std::uint8_t y = std::uint8_t(std::min(255, 20 + filled + exposure / 20));
    for (std::size_t k = 0; k < buffers[index].size(); k += 2) {
      buffers[index][k] = y;
      buffers[index][k + 1] = 128;
    }
    ++filled;
  }

  int open(const std::string& p) override {
    if (p != path) return fail(ENOENT);
    return 42;
  }
  int close(int) override { return closed = true, 0; }
  void* mmap(std::size_t length, int, std::int64_t offset) override {
    const std::size_t k = std::size_t(offset / 4096);
    return k < buffers.size() && length == buffers[k].size() ? buffers[k].data() : nullptr;
  }
  int munmap(void*, std::size_t) override { return ++unmapped, 0; }
  int wait_readable(int, double) override { return stall || queued.empty() ? 0 : 1; }
  int ioctl(int fd, unsigned long request, void* arg) override {
    if (fd != 42) return fail(EBADF);
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* c = static_cast<v4l2_capability*>(arg);
        std::memset(c, 0, sizeof *c);
        std::strcpy(reinterpret_cast<char*>(c->card), "fake camera");
        std::strcpy(reinterpret_cast<char*>(c->driver), "fake");
        c->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* d = static_cast<v4l2_fmtdesc*>(arg);
        if (d->index >= formats.size()) return fail(EINVAL);
        d->pixelformat = formats[d->index];
        return 0;
      }
      case VIDIOC_S_FMT: {
        if (reject_format) return fail(EINVAL);
        fmt = *static_cast<v4l2_format*>(arg);
        fmt.fmt.pix.width = std::min<std::uint32_t>(fmt.fmt.pix.width, std::uint32_t(max_w));
        fmt.fmt.pix.height = std::min<std::uint32_t>(fmt.fmt.pix.height, std::uint32_t(max_h));
        fmt.fmt.pix.bytesperline = 2 * fmt.fmt.pix.width;
        *static_cast<v4l2_format*>(arg) = fmt;
        return 0;
      }
      case VIDIOC_G_FMT:
        return *static_cast<v4l2_format*>(arg) = fmt, 0;
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        r->count = std::min<std::uint32_t>(r->count, 3);
        buffers.assign(r->count, std::vector<std::uint8_t>(fmt.fmt.pix.bytesperline * fmt.fmt.pix.height));
        frames.assign(r->count, {});
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffers.size()) return fail(EINVAL);
        b->length = std::uint32_t(buffers[b->index].size());
        b->m.offset = b->index * 4096;
        return 0;
      }
      case VIDIOC_QBUF: {
        const std::uint32_t index = static_cast<v4l2_buffer*>(arg)->index;
        if (streaming) fill(index);
        return queued.push_back(index), 0;
      }
      case VIDIOC_STREAMON:
        for (std::uint32_t index : queued) fill(index);
        return streaming = true, 0;
      case VIDIOC_STREAMOFF:
        return streaming = false, streamoff = true, 0;
      case VIDIOC_DQBUF: {
        if (!streaming || queued.empty()) return fail(EAGAIN);
        if (delivered == dqbuf_error_at) return fail(EIO);
        auto* b = static_cast<v4l2_buffer*>(arg);
        b->index = queued.front();
        queued.pop_front();
        b->sequence = frames[b->index].sequence;
        b->timestamp = frames[b->index].timestamp;
        b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
        ++delivered;
        return 0;
      }
      case VIDIOC_QUERYCTRL: {
        auto* q = static_cast<v4l2_queryctrl*>(arg);
        if (q->id != V4L2_CID_EXPOSURE_ABSOLUTE || !has_exposure) return fail(EINVAL);
        q->minimum = 1;
        q->maximum = 5000;
        q->flags = 0;
        return 0;
      }
      case VIDIOC_S_CTRL: {
        auto* c = static_cast<v4l2_control*>(arg);
        if (c->id == V4L2_CID_EXPOSURE_ABSOLUTE) exposure = c->value;
        return c->id == V4L2_CID_EXPOSURE_ABSOLUTE || c->id == V4L2_CID_EXPOSURE_AUTO ? 0 : (errno = EINVAL, -1);
      }
      default:
        return fail(ENOTTY);
    }
  }
};

double mean(const RawFrame& f) {
  double s = 0;
  for (auto v : f.pixels.data) s += v;
  return s / double(f.pixels.data.size());
}

TEST(V4l2Camera, NegotiatesStreamsAndShutsDownCleanly) {
  auto fake = std::make_shared<FakeDriver>();
  {
    V4l2Camera cam(fake, {"/dev/video7", 1280, 720, 4, 1.0});
    EXPECT_EQ(cam.width(), 640);  // the driver's largest
    EXPECT_EQ(cam.height(), 480);
    EXPECT_EQ(cam.pixel_format(), std::uint32_t(V4L2_PIX_FMT_YUYV));  // MJPG is not converted
    EXPECT_EQ(cam.settings()["format"], "YUYV");
    EXPECT_EQ(cam.settings()["card"], "fake camera");
    for (int k = 0; k < 5; ++k) {
      // Every frame already filled when capture() is called is stale.
      const int filled_before = fake->filled;
      const RawFrame f = cam.capture();
      const int sequence = int(cam.last_sequence());
      EXPECT_GE(sequence, filled_before);
      EXPECT_EQ(f.pixels.width, 640);
      EXPECT_NEAR(mean(f), 255.0 * (20 + sequence + 5 - 16) / 219.0, 1.5);  // BT.601 video range
    }
    const double before = mean(cam.capture());
    cam.set_exposure(0.2);  // 2000 units: 100 brighter in Y; the queued frames still hold the old exposure
    EXPECT_EQ(fake->exposure, 2000);
    EXPECT_GT(mean(cam.capture()), before + 90);
    EXPECT_DOUBLE_EQ(cam.settings()["exposure_s"].get<double>(), 0.2);
  }
  EXPECT_TRUE(fake->streamoff);
  EXPECT_EQ(fake->unmapped, 3);
  EXPECT_TRUE(fake->closed);
}

TEST(V4l2Camera, ReportsDeviceAndStreamErrors) {
  auto fake = std::make_shared<FakeDriver>();
  EXPECT_NE(test::error_of([&] {
              V4l2Camera(fake, {"/dev/video0"});
            }).find("/dev/video0: cannot open the video device (No such file or directory)"),
            std::string::npos);
  fake->reject_format = true;
  EXPECT_NE(test::error_of([&] { V4l2Camera(fake, {"/dev/video7"}); }).find("rejected the format YUYV"),
            std::string::npos);
  EXPECT_TRUE(fake->closed);  // nothing left open after a failed start
  fake->reject_format = false;
  fake->formats = {V4L2_PIX_FMT_MJPEG};
  EXPECT_NE(test::error_of([&] { V4l2Camera(fake, {"/dev/video7"}); }).find("it has: MJPG"), std::string::npos);
  fake->formats = {V4L2_PIX_FMT_YUYV};

  {
    V4l2Camera cam(fake, {"/dev/video7", 320, 240});
    for (int k = 0; k < 3; ++k) cam.capture();
    fake->dqbuf_error_at = fake->delivered;
    const std::string e = test::error_of([&] { cam.capture(); });
    EXPECT_NE(e.find("dequeuing a frame failed (VIDIOC_DQBUF) (Input/output error)"), std::string::npos) << e;
  }
  fake->dqbuf_error_at = -1;
  fake->stall = true;
  {
    V4l2Camera cam(fake, {"/dev/video7", 320, 240, 3, 0.05});
    EXPECT_NE(test::error_of([&] { cam.capture(); }).find("no frame within"), std::string::npos);
  }
  fake->stall = false;
  fake->has_exposure = false;
  V4l2Camera cam(fake, {"/dev/video7", 320, 240});
  EXPECT_NE(test::error_of([&] { cam.set_exposure(0.01); }).find("has no absolute exposure control"),
            std::string::npos);
}

TEST(V4l2Camera, ListsCaptureDevices) {
  test::TempDir dev;
  for (const char* name : {"video7", "video3", "null"}) std::ofstream(dev / name) << "";
  FakeDriver fake;
  fake.path = (dev / "video7").string();
  const std::vector<CameraListing> found = list_v4l2_cameras(fake, dev.path().string());
  ASSERT_EQ(found.size(), 1u);  // video3 does not open, null is no video node
  EXPECT_EQ(found[0].id, "v4l2:" + fake.path);
  EXPECT_EQ(found[0].description, "fake camera (fake)");
  EXPECT_TRUE(list_v4l2_cameras(fake, (dev / "none").string()).empty());
}

}  // namespace
}  // namespace biscale::capture
