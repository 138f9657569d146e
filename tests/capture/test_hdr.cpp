#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "../common/test_util.hpp"
#include "biscale/capture/hdr.hpp"
#include "biscale/capture/virtual_lab.hpp"
#include "biscale/core/json_util.hpp"

namespace biscale::capture {
namespace {

// A radiance ramp over four decades: 48 levels, each a 16 x 16 block.
constexpr int kLevels = 48, kBlock = 16;
double level_radiance(int k) { return std::pow(10.0, -4.0 + 4.0 * k / (kLevels - 1)); }

struct RampScene {
  CameraModel camera;
  VirtualLabSettings settings;
  ImageF radiance;
  RampScene() {
    camera.width = kLevels * kBlock;
    camera.height = kBlock;
    camera.cx = camera.width / 2.0;
    camera.cy = camera.height / 2.0;
    settings.sensitivity = 1.0;
    settings.full_well_e = 20000;
    settings.read_noise_e = 5;
    radiance = ImageF(camera.width, camera.height, 3);
    for (int y = 0; y < camera.height; ++y)
      for (int x = 0; x < camera.width; ++x)
        for (int c = 0; c < 3; ++c) radiance.at(x, y, c) = float(level_radiance(x / kBlock) * (1.0 - 0.2 * c));
  }
};

void expect_recovered(const RampScene& s, const CameraResponse& truth, const CameraResponse& used) {
  const VirtualSensor sensor(s.camera, truth, s.settings, 7);
  // Exposures 4 stops apart, from saturating the brightest level at the
  // longest to resolving the darkest.
  std::vector<RawFrame> bracket;
  for (int e = 0; e < 6; ++e) bracket.push_back(sensor.expose(s.radiance, 0.8 * std::pow(4.0, e), std::uint64_t(e)));
  const HdrImage hdr = merge_hdr(bracket, used);
  double worst = 0.0;
  for (int k = 0; k < kLevels; ++k)
    for (int c = 0; c < 3; ++c) {
      double sum = 0.0;
      for (int y = 0; y < kBlock; ++y)
        for (int x = k * kBlock; x < (k + 1) * kBlock; ++x) sum += hdr.radiance.at(x, y, c);
      const double mean = sum / (kBlock * kBlock), want = s.radiance.at(k * kBlock, 0, c);
      worst = std::max(worst, std::abs(mean / want - 1.0));
      EXPECT_NEAR(mean / want, 1.0, 0.01) << "level " << k << " channel " << c;
    }
  EXPECT_EQ(hdr.saturated, 0u);
  std::printf("HDR merge over 4 decades (block means): worst relative error %.3f%%\n", 100 * worst);
}

TEST(Hdr, MergeRecoversRadianceAcrossFourDecadesLinear) {
  const RampScene s;
  expect_recovered(s, CameraResponse::linear(), CameraResponse::linear());
}

TEST(Hdr, MergeRecoversRadianceWithANonLinearResponse) {
  const RampScene s;
  expect_recovered(s, CameraResponse::gamma(2.2), CameraResponse::gamma(2.2));
}

TEST(Hdr, SaturatedAndBlackValuesDoNotLeak) {
  // Two exposures: one saturated, one fine. The merge must equal the fine one.
  RawFrame a, b;
  a.bit_depth = b.bit_depth = 12;
  a.exposure_s = 1.0;
  b.exposure_s = 8.0;
  a.pixels = Image<std::uint16_t>(2, 1, 3, 1000);
  b.pixels = Image<std::uint16_t>(2, 1, 3, 4095);
  b.pixels.at(1, 0, 0) = 2;  // black-level noise in the long exposure
  a.pixels.at(1, 0, 0) = 0;
  const std::vector<RawFrame> bracket{a, b};
  const HdrImage hdr = merge_hdr(bracket, CameraResponse::linear());
  EXPECT_NEAR(hdr.radiance.at(0, 0, 0), 1000.0 / 4095.0, 1e-6);
  EXPECT_EQ(hdr.valid.at(0, 0), 1);
  EXPECT_EQ(hdr.valid.at(1, 0), 0);  // channel R is black in both
  EXPECT_EQ(hdr.dark, 1u);
}

TEST(Hdr, CalibrationRecoversTheResponse) {
  RampScene s;
  s.settings.read_noise_e = 2;
  const CameraResponse truth = CameraResponse::gamma(2.2);
  const VirtualSensor sensor(s.camera, truth, s.settings, 9);
  std::vector<RawFrame> stack;
  for (int e = 0; e < 7; ++e) stack.push_back(sensor.expose(s.radiance, 2.0 * std::pow(3.0, e), std::uint64_t(e)));
  const CameraResponse got = calibrate_response(stack);
  double worst = 0.0;
  // The absolute scale of a calibrated response is arbitrary: compare shapes.
  for (double z = 0.1; z <= 0.9; z += 0.05)
    for (int c = 0; c < 3; ++c) {
      const double g = got.exposure(c, z) / got.exposure(c, 0.5), t = truth.exposure(c, z) / truth.exposure(c, 0.5);
      worst = std::max(worst, std::abs(g / t - 1.0));
    }
  std::printf("Debevec-Malik calibration of a gamma-2.2 sensor: worst relative error %.2f%% on z in [0.1, 0.9]\n",
              100 * worst);
  EXPECT_LT(worst, 0.03);
}

TEST(Hdr, ResponseFilesRoundTripAndRejectBadTables) {
  test::TempDir dir;
  const CameraResponse r = CameraResponse::gamma(1.7);
  json_util::write_file(dir / "r.json", r.to_json());
  EXPECT_EQ(CameraResponse::read(dir / "r.json").tables(), r.tables());
  EXPECT_THROW(CameraResponse({std::vector<double>{0.0, 1.0}, {0.0, 1.0}, {1.0, 0.5}}), Error);
  EXPECT_NE(test::error_of([&] {
              load_response("cubic", ".", "rig.json: camera: response");
            }).find("rig.json: camera: response: the camera response must be"),
            std::string::npos);
}

TEST(HdrMerge, OptionsAreValidatedByField) {
  EXPECT_NO_THROW(HdrOptions{}.validate());
  EXPECT_NE(test::error_of([] { HdrOptions{0.5, 0.4}.validate(); }).find("dark = 0.5"), std::string::npos);
  EXPECT_NE(test::error_of([] { HdrOptions{0.0, 1.5}.validate(); }).find("saturated = 1.5"), std::string::npos);
}

TEST(ResponseCalibration, OptionsAreValidatedByField) {
  EXPECT_NO_THROW(ResponseCalibrationOptions{}.validate());
  EXPECT_EQ(test::error_of([] {
              ResponseCalibrationOptions{8, 50.0}.validate();
            }),
            "response calibration options: levels must be 16 to 4096, not 8");
  EXPECT_EQ(test::error_of([] {
              ResponseCalibrationOptions{256, -1.0}.validate();
            }),
            "response calibration options: smoothness must be non-negative and finite, not -1");
  // The entry point checks them before it reads the frames.
  EXPECT_NE(test::error_of([] {
              calibrate_response({}, ResponseCalibrationOptions{256, std::nan("")});
            }).find("smoothness"),
            std::string::npos);
}

}  // namespace
}  // namespace biscale::capture
