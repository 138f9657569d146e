#include <gtest/gtest.h>

#include "../common/test_util.hpp"
#include "biscale/capture/rig.hpp"
#include "biscale/capture/virtual_inks.hpp"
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

class VirtualInks : public ::testing::Test {
 protected:
  VirtualInkSet inks = VirtualInkSet::read(test::samples_dir() / "inks" / "virtual_inks.json");
};

TEST_F(VirtualInks, AreReciprocalAndConserveEnergy) {
  std::mt19937 rng(1);
  double max_albedo = 0.0;
  for (int combo = 0; combo < 16; ++combo) {
    std::vector<std::uint8_t> c(4);
    for (int k = 0; k < 4; ++k) c[k] = (combo >> k) & 1 ? 255 : 0;
    const VirtualInkBrdf b = inks.brdf(c);
    for (int k = 0; k < 300; ++k) {
      const Vec3 wi = test::random_upper(rng), wo = test::random_upper(rng);
      EXPECT_LT(test::rel_diff(b.eval(wi, wo), b.eval(wo, wi)), 1e-12);
    }
    for (double t : {0.0, 0.7, 1.3}) {
      const Rgb a = test::directional_albedo(b, from_spherical(t, 0.2), 300, 600);
      max_albedo = std::max(max_albedo, a.maxCoeff());
      EXPECT_LE(a.maxCoeff(), 1.0) << "combination " << combo;
    }
  }
  std::printf("virtual inks: largest directional albedo over the 16 extreme combinations %.3f\n", max_albedo);
}

TEST_F(VirtualInks, WhiteInkRoughensAndColourInksTint) {
  const VirtualInkBrdf bare = inks.brdf({0, 0, 0, 0}), white = inks.brdf({0, 0, 0, 255}),
                       red = inks.brdf({255, 0, 0, 0});
  EXPECT_GT(white.alpha, 2.5 * bare.alpha);
  EXPECT_GT(white.diffuse.minCoeff(), 5 * bare.diffuse.maxCoeff());
  EXPECT_LT(white.specular.maxCoeff(), 0.5 * bare.specular.maxCoeff());
  const Vec3 wi = from_spherical(0.3, 0.0), wo = from_spherical(0.3, kPi);
  const Rgb r = red.eval(wi, wo);
  EXPECT_GT(r[0], 2 * r[1]);
  EXPECT_GT(r[0], 2 * r[2]);
}

TEST_F(VirtualInks, AreSmoothInTheInkAmounts) {
  const Vec3 wi = from_spherical(0.4, 0.1), wo = from_spherical(0.5, 2.9);
  for (double base : {0.0, 0.3, 0.7}) {
    const Rgb a = inks.brdf_continuous({base, 0.2, 0.4, base}).eval(wi, wo);
    const Rgb b = inks.brdf_continuous({base + 1e-4, 0.2, 0.4, base + 1e-4}).eval(wi, wo);
    EXPECT_LT(test::rel_diff(a, b), 1e-3);
  }
}

}  // namespace
}  // namespace biscale::capture
