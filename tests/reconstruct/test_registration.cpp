#include <gtest/gtest.h>

#include "../common/test_util.hpp"
#include "biscale/capture/session.hpp"
#include "biscale/capture/virtual_lab.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/reconstruct/registration.hpp"
#include "biscale/reconstruct/tile_samples.hpp"

using nlohmann::json;

namespace biscale::reconstruct {
namespace {

// A virtual session of the full paper chart with a deliberately large hidden
// misplacement, then registration from the session's frames alone.
TEST(Registration, RecoversTheHiddenChartPlacement) {
  test::TempDir dir;
  charts::InkChartOptions o;
  o.randomize = true;
  const charts::InkChart chart = charts::layout_ink_chart(o);
  const json rig_json = {{"format", "biscale-rig"},
                         {"version", 1},
                         {"camera",
                          {{"width", 640},
                           {"height", 640},
                           {"fx", 1550.0},
                           {"fy", 1550.0},
                           {"cx", 319.5},
                           {"cy", 319.5},
                           {"distortion", {-0.06, 0.02, 0.0, 0.0, 0.0}},
                           {"bit_depth", 12},
                           {"response", {{"gamma", 1.8}}}}},
                         {"camera_pose", {{"position_mm", {56.4, -120.0, 260.0}}, {"look_at_mm", {56.4, 55.6, 0.0}}}},
                         {"light",
                          {{"length_mm", 250.0},
                           {"diameter_mm", 8.0},
                           {"height_mm", 50.0},
                           {"radiance", {1.0, 1.0, 1.0}},
                           {"axis", {1.0, 0.0, 0.0}}}},
                         {"trajectory", {{"start_mm", {56.4, -60.0}}, {"end_mm", {56.4, 180.0}}, {"steps", 6}}},
                         {"exposures_s", {0.002, 0.008}},
                         {"virtual",
                          {{"inks", (test::samples_dir() / "inks" / "virtual_inks.json").string()},
                           {"sensitivity", 1250.0},
                           {"max_offset_mm", 2.0},
                           {"max_rotation_rad", 0.02}}}};
  json_util::write_file(dir / "rig.json", rig_json);
  const capture::Rig rig = capture::read_rig(dir / "rig.json");
  const capture::VirtualRig v = capture::make_virtual_rig(rig, chart, 11, "rig");
  const auto& lab = v.lab;
  capture::SessionOptions so;
  so.out = dir / "session";
  capture::run_session(rig, v.response, *v.camera, *v.stage, so);

  const ChartPose pose = register_chart(rig, chart, session_mean_image(dir / "session"), "session");
  const json truth = lab->truth();
  const Eigen::Vector2d offset(truth["chart_offset_mm"][0].get<double>(), truth["chart_offset_mm"][1].get<double>());
  const double rotation = truth["chart_rotation_rad"].get<double>();
  std::printf(
      "registration: %zu markers, reprojection rms %.3f px; offset error %.4f mm, rotation error %.5f rad, "
      "tilt %.5f rad (truth offset %.3f %.3f mm, rotation %.4f rad)\n",
      pose.detection.found_ids.size(), pose.reprojection_rms_px,
      (pose.chart_to_world_translation.head<2>() - offset).norm(), pose.in_plane_rotation() - rotation, pose.tilt(),
      offset.x(), offset.y(), rotation);
  EXPECT_EQ(pose.detection.found_ids.size(), 8u);
  EXPECT_LT(pose.reprojection_rms_px, 0.8);
  EXPECT_LT((pose.chart_to_world_translation.head<2>() - offset).norm(), 0.05);
  EXPECT_NEAR(pose.chart_to_world_translation.z(), 0.0, 0.2);
  EXPECT_NEAR(pose.in_plane_rotation(), rotation, 1e-3);
  EXPECT_LT(pose.tilt(), 2e-3);
  // Every tile centre lands where the lab put it.
  const double c = std::cos(rotation), s = std::sin(rotation);
  double worst = 0.0;
  for (const auto& t : chart.tiles) {
    const Eigen::Vector2d q = chart.to_mm(t.rect.centre());
    const Eigen::Vector2d w(c * q.x() - s * q.y() + offset.x(), s * q.x() + c * q.y() + offset.y());
    worst = std::max(worst, (pose.to_world(q).head<2>() - w).norm());
  }
  std::printf("registration: worst tile-centre error %.4f mm\n", worst);
  EXPECT_LT(worst, 0.05);  // a quarter of a camera pixel

  // Step 2: the pixels seeing each tile interior, checked against where the
  // lab's own rays hit the (misplaced) chart.
  const std::vector<TileSamples> samples = tile_samples(rig, chart, pose);
  std::size_t total = 0, outside = 0;
  double worst_point = 0.0;
  for (const TileSamples& ts : samples) {
    // What matters: no pixel sees another tile (the inset absorbs the
    // registration error at the interior's edge).
    const charts::PixelRect& r = chart.tiles[std::size_t(ts.tile)].rect;
    for (const PixelSample& p : ts.pixels) {
      ++total;
      const Eigen::Vector2d truth_px = chart.to_px(lab->chart_point(p.x, p.y));
      worst_point = std::max(worst_point, (lab->chart_point(p.x, p.y) - p.chart_mm).norm());
      outside +=
          truth_px.x() < r.x || truth_px.x() > r.x + r.width || truth_px.y() < r.y || truth_px.y() > r.y + r.height;
      EXPECT_NEAR(p.view.norm(), 1.0, 1e-12);
      EXPECT_GT(p.view.z(), 0.0);
    }
  }
  std::printf("geometry: %zu pixels in %zu tile interiors (%.1f per tile), worst chart-point error %.4f mm\n", total,
              samples.size(), double(total) / samples.size(), worst_point);
  EXPECT_EQ(outside, 0u);
  EXPECT_LT(worst_point, 0.15);  // under a camera pixel, and half the 0.31 mm inset
  for (const TileSamples& ts : samples) EXPECT_GE(ts.pixels.size(), 4u) << "tile " << ts.tile;
  // A good registration flags no tile; one whose error reaches past the
  // insets flags them all, and a tile seen only in part is flagged alone.
  auto poor = poorly_registered(chart, samples, pose.position_error_px());
  EXPECT_EQ(std::count(poor.begin(), poor.end(), true), 0);
  const double scale = std::sqrt(double(total) / double(samples.size() * 12 * 12));  // camera px per chart px
  poor = poorly_registered(chart, samples, 1.5 * scale * o.inset_px);
  EXPECT_EQ(std::count(poor.begin(), poor.end(), true), std::ptrdiff_t(samples.size()));
  std::vector<TileSamples> cut = samples;
  cut[7].pixels.resize(cut[7].pixels.size() / 3);
  poor = poorly_registered(chart, cut, pose.position_error_px());
  EXPECT_EQ(std::count(poor.begin(), poor.end(), true), 1);
  EXPECT_TRUE(poor[7]);

  const LightSegment seg = light_segment(rig, 2);
  EXPECT_NEAR((seg.b - seg.a).norm(), 250.0, 1e-9);
  EXPECT_NEAR(0.5 * (seg.a + seg.b).y(), rig.positions[2].y(), 1e-12);
}

TEST(Registration, NamesWhatIsMissing) {
  const capture::Rig rig = capture::read_rig(test::samples_dir() / "rig" / "virtual_rig.json");
  const charts::InkChart chart = charts::layout_ink_chart({});
  const std::string e =
      test::error_of([&] { register_chart(rig, chart, ImageF(1024, 1024, 3, 0.1f), "session/frames"); });
  EXPECT_NE(e.find("session/frames: found 0 of the chart's 8 fiducial markers"), std::string::npos) << e;
  EXPECT_NE(test::error_of([&] {
              register_chart(rig, chart, ImageF(100, 100, 3), "x");
            }).find("the rig's camera 1024 x 1024"),
            std::string::npos);
  test::TempDir dir;
  EXPECT_NE(test::error_of([&] { session_mean_image(dir.path()); }).find("not a capture session"), std::string::npos);
}

}  // namespace
}  // namespace biscale::reconstruct
