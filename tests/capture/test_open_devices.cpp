#include <gtest/gtest.h>

#include <cmath>

#include "../common/test_util.hpp"
#include "biscale/capture/open_devices.hpp"

namespace biscale::capture {
namespace {

// Only Aravis's in-process Fake interface: nothing leaves the machine.
OpenCameraOptions fake_only() {
  OpenCameraOptions o;
  o.interfaces = AravisInterfaces::parse("fake");
  return o;
}

TEST(OpenDevices, CamerasByNameOfTheRigsSize) {
  EXPECT_TRUE(is_real_camera("aravis:Fake_1"));
  EXPECT_TRUE(is_real_camera("v4l2:/dev/video0"));
  EXPECT_FALSE(is_real_camera("virtual"));
  CameraModel rig_camera;
  {
    configure_aravis_interfaces(fake_only().interfaces);
    AravisOptions probe_options;
    probe_options.id = "Fake_1";
    const AravisCamera probe(probe_options);
    rig_camera.width = probe.width();
    rig_camera.height = probe.height();
  }
  const std::unique_ptr<Camera> camera = open_camera("aravis:Fake_1", rig_camera, fake_only());
  EXPECT_EQ(camera->id(), "aravis:Fake_1");
  const RawFrame frame = camera->capture();
  EXPECT_EQ(frame.pixels.width, rig_camera.width);

  CameraModel other = rig_camera;
  other.width += 8;
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "aravis:Fake_1: the camera delivers",
                      test::error_of([&] { (void)open_camera("aravis:Fake_1", other, fake_only()); }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "no such backend",
                      test::error_of([&] { (void)open_camera("gphoto:canon", rig_camera, fake_only()); }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "/nonexistent/video9",
                      test::error_of([&] { (void)open_camera("v4l2:/nonexistent/video9", rig_camera, fake_only()); }));
}

TEST(OpenDevices, CameraOptionsAreValidatedByField) {
  EXPECT_NO_THROW(OpenCameraOptions{}.validate());
  OpenCameraOptions o;
  o.gain = std::nan("");
  EXPECT_EQ(test::error_of([&] { o.validate(); }),
            "open camera options: gain must be finite (negative: as the camera is set), not nan");
  o = {};
  o.trigger.clear();
  EXPECT_NE(test::error_of([&] { open_camera("v4l2:/dev/video99", CameraModel{}, o); }).find("trigger must be"),
            std::string::npos);
}

TEST(OpenDevices, StagesByKind) {
  const CommandStageOptions command{"true", 5.0};
  EXPECT_EQ(open_stage("command", command, nullptr)->id(), "command");
  EXPECT_EQ(open_stage("manual", command, nullptr)->id(), "manual");
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "no such kind",
                      test::error_of([&] { (void)open_stage("robot", command, nullptr); }));
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "command", test::error_of([&] {
                        (void)open_stage("command", CommandStageOptions{"", 5.0}, nullptr);
                      }));
}

}  // namespace
}  // namespace biscale::capture
