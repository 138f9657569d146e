#include <gtest/gtest.h>

#include <functional>

#include "../common/test_util.hpp"
#include "biscale/capture/rig.hpp"
#include "biscale/core/json_util.hpp"

using nlohmann::json;

namespace biscale::capture {
namespace {

TEST(Rig, ReadsTheSampleRig) {
  const Rig rig = read_rig(test::samples_dir() / "rig" / "virtual_rig.json");
  EXPECT_EQ(rig.camera.width, 1024);
  EXPECT_EQ(rig.positions.size(), 64u);
  EXPECT_NEAR(rig.positions.front().y(), -80.0, 1e-12);
  EXPECT_NEAR(rig.positions.back().y(), 200.0, 1e-12);
  // The look-at pose puts the target on the optical axis and the camera above.
  const Vec3 target(56.4, 55.6, 0.0);
  const Vec3 in_camera = rig.pose.rotation * target + rig.pose.translation;
  EXPECT_NEAR(in_camera.x(), 0.0, 1e-9);
  EXPECT_NEAR(in_camera.y(), 0.0, 1e-9);
  EXPECT_GT(in_camera.z(), 0.0);
  EXPECT_NEAR((rig.pose.centre() - Vec3(56.4, -150.0, 300.0)).norm(), 0.0, 1e-9);
  // +y of the chart is up in the image (camera y points down).
  EXPECT_LT((rig.pose.rotation * Vec3::UnitY()).y(), 0.0);
  // Round trip through JSON.
  const Rig back = rig_from_json(rig_to_json(rig), "round trip");
  EXPECT_EQ(rig_to_json(back), rig_to_json(rig));
}

TEST(Rig, BadFilesGiveClearErrors) {
  test::TempDir dir;
  const json good = json_util::parse_file(test::samples_dir() / "rig" / "virtual_rig.json");
  auto error_with = [&](const std::function<void(json&)>& edit) {
    json j = good;
    edit(j);
    json_util::write_file(dir / "rig.json", j);
    return test::error_of([&] { read_rig(dir / "rig.json"); });
  };
  auto expect_has = [](const std::string& e, const std::string& part) {
    EXPECT_NE(e.find(part), std::string::npos) << e;
  };
  expect_has(error_with([](json& j) { j.erase("light"); }), "rig.json: missing field 'light'");
  expect_has(error_with([](json& j) { j["version"] = 3; }), "newer than this biscale");
  expect_has(error_with([](json& j) { j["exposures_s"] = {0.01, 0.005}; }), "strictly increasing");
  expect_has(error_with([](json& j) { j["camera_pose"]["position_mm"] = {0, 0, -10}; }), "above the sample plane");
  expect_has(error_with([](json& j) { j["light"]["axis"] = {0, 0, 1}; }), "parallel to the sample plane");
  expect_has(error_with([](json& j) { j["camera"]["fx"] = -1; }), "camera: field 'fx' = -1 is outside");
  expect_has(error_with([](json& j) { j["trajectory"]["steps"] = 0; }), "field 'steps' = 0 is outside");
  expect_has(test::error_of([&] { read_rig(dir / "absent.json"); }), "absent.json: file not found");
}

}  // namespace
}  // namespace biscale::capture
