#include <gtest/gtest.h>

#include <cmath>

#include "../common/test_util.hpp"
#include "biscale/capture/aravis_camera.hpp"

namespace biscale::capture {
namespace {

// Before anything in this program enumerates devices: only Aravis's
// in-process Fake interface, so that no discovery packet leaves the machine.
const bool kFakeOnly = [] {
  configure_aravis_interfaces(AravisInterfaces::parse("fake"));
  return true;
}();

double mean(const RawFrame& f) {
  double s = 0;
  for (auto v : f.pixels.data) s += v;
  return s / double(f.pixels.data.size());
}

TEST(AravisCamera, AcquiresFromTheFakeCameraAndFollowsExposure) {
  ASSERT_TRUE(kFakeOnly);
  const auto cameras = list_aravis_cameras();
  ASSERT_EQ(cameras.size(), 1u);
  EXPECT_EQ(cameras[0].id, "aravis:Fake_1");
  AravisOptions o;
  o.id = "Fake_1";
  o.pixel_format = "Mono8";
  o.gain = 1.0;
  AravisCamera cam(o);
  EXPECT_EQ(cam.id(), "aravis:Fake_1");
  EXPECT_EQ(cam.settings()["pixel_format"], "Mono8");
  cam.set_exposure(0.0002);
  const RawFrame dim = cam.capture();
  cam.set_exposure(0.0008);
  const RawFrame bright = cam.capture();
  std::printf("fake camera %d x %d: mean %.1f at 0.2 ms, %.1f at 0.8 ms\n", dim.pixels.width, dim.pixels.height,
              mean(dim), mean(bright));
  EXPECT_EQ(dim.pixels.width, cam.width());
  EXPECT_EQ(dim.bit_depth, 8);
  EXPECT_NEAR(dim.exposure_s, 0.0002, 1e-7);
  EXPECT_NEAR(bright.exposure_s, 0.0008, 1e-7);
  EXPECT_GT(mean(bright), 1.5 * mean(dim));
  EXPECT_NEAR(cam.settings()["exposure_s"].get<double>(), 0.0008, 1e-7);
}

TEST(AravisCamera, PixelFormatsAndRegionOfInterest) {
  ASSERT_TRUE(kFakeOnly);
  {
    AravisOptions o;
    o.id = "Fake_1";
    o.pixel_format = "Mono16";
    o.roi_x = 8;
    o.roi_y = 4;
    o.roi_width = 128;
    o.roi_height = 96;
    AravisCamera cam(o);
    const RawFrame f = cam.capture();
    EXPECT_EQ(f.bit_depth, 16);
    EXPECT_EQ(f.pixels.width, 128);
    EXPECT_EQ(f.pixels.height, 96);
  }
  for (const char* format : {"RGB8", "BayerRG8"}) {
    AravisOptions o;
    o.id = "Fake_1";
    o.pixel_format = format;
    AravisCamera cam(o);
    const RawFrame f = cam.capture();
    EXPECT_EQ(f.pixels.channels, 3);
    EXPECT_GT(mean(f), 0.0) << format;
  }
  AravisOptions yuv;
  yuv.id = "Fake_1";
  yuv.pixel_format = "YUV422_8";
  const std::string e = test::error_of([&] { AravisCamera{yuv}; });
  EXPECT_NE(e.find("pixel format YUV422_8 is not offered; the camera has BayerBG8"), std::string::npos) << e;
}

TEST(AravisCamera, ReportsABadIdAndATimeout) {
  ASSERT_TRUE(kFakeOnly);
  AravisOptions bad;
  bad.id = "Basler-000";
  const std::string e = test::error_of([&] { AravisCamera{bad}; });
  EXPECT_NE(e.find("aravis:Basler-000: no such camera on the enabled interfaces (found: aravis:Fake_1)"),
            std::string::npos)
      << e;
  // Waiting on a hardware trigger that comes every 5 s (the fake camera's
  // line input runs at the frame rate): a capture that happens to catch a
  // trigger succeeds, and the one after it must time out.
  AravisOptions wired;
  wired.id = "Fake_1";
  wired.hardware_trigger = true;
  wired.trigger_source = "Line0";
  wired.frame_rate_hz = 0.2;
  wired.timeout_s = 0.3;
  AravisCamera cam(wired);
  std::string t = "no error";
  for (int k = 0; k < 3 && t == "no error"; ++k) t = test::error_of([&] { cam.capture(); });
  EXPECT_NE(t.find("no frame within 0.3"), std::string::npos) << t;
}

TEST(AravisCamera, OptionsAreValidatedByField) {
  const auto error = [](auto edit) {
    AravisOptions o;
    o.id = "Fake_1";
    edit(o);
    return test::error_of([&] { o.validate(); });
  };
  EXPECT_EQ(error([](auto&) {}), "no error");
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "id is empty", error([](auto& o) { o.id.clear(); }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "region of interest", error([](auto& o) { o.roi_width = -4; }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "gain must be finite", error([](auto& o) { o.gain = NAN; }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "frame_rate_hz", error([](auto& o) { o.frame_rate_hz = -1.0; }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "timeout_s must be positive", error([](auto& o) { o.timeout_s = 0; }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "retries", error([](auto& o) { o.retries = -1; }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "buffers must be at least 2, not 1",
                      error([](auto& o) { o.buffers = 1; }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "trigger_source", error([](auto& o) {
                        o.hardware_trigger = true;
                        o.trigger_source.clear();
                      }));
  // The camera's constructor checks them before it opens anything.
  AravisOptions bad;
  bad.id = "Fake_1";
  bad.buffers = 0;
  EXPECT_THROW(AravisCamera{bad}, Error);
}

}  // namespace
}  // namespace biscale::capture
