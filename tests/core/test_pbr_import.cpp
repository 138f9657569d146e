#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "../common/test_util.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/pbr_import.hpp"

namespace fs = std::filesystem;

namespace biscale {
namespace {

const SvbrdfParameterMaps& maps_of(const Svbrdf& s) { return std::get<SvbrdfParameterMaps>(s.reflectance); }

TEST(PbrImport, ImportsTheBundledMetalSet) {
  const PbrTextureSet set = PbrTextureSet::find_in(test::samples_dir() / "ambientcg" / "Metal049A");
  ASSERT_TRUE(set.metalness.has_value());
  EXPECT_EQ(set.convention, NormalConvention::OpenGL);
  SvbrdfReport report;
  Svbrdf s = import_pbr(set, {}, &report);
  EXPECT_EQ(s.width, 128);
  EXPECT_EQ(s.height, 128);
  EXPECT_NO_THROW(validate_svbrdf(s, "test"));
  const auto& m = maps_of(s);
  EXPECT_EQ(m.model->name, "microfacet-ggx");
  // Source values, decoded independently here.
  const cv::Mat color = cv::imread(set.base_color.string(), cv::IMREAD_COLOR);
  const cv::Mat metal = cv::imread(set.metalness->string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat rough = cv::imread(set.roughness.string(), cv::IMREAD_GRAYSCALE);
  for (int y = 0; y < 128; y += 17)
    for (int x = 0; x < 128; x += 13) {
      const std::size_t k = std::size_t(y) * 128 + x;
      const double mv = metal.at<unsigned char>(y, x) / 255.0;
      const double r = color.at<cv::Vec3b>(y, x)[2] / 255.0;  // OpenCV is BGR
      const double base = r <= 0.04045 ? r / 12.92 : std::pow((r + 0.055) / 1.055, 2.4);
      EXPECT_NEAR(m.values[k * 8 + 0], base * (1 - mv), 1e-5);
      EXPECT_NEAR(m.values[k * 8 + 3], 0.04 * (1 - mv) + base * mv, 1e-5);
      const double a = std::pow(rough.at<unsigned char>(y, x) / 255.0, 2);
      EXPECT_NEAR(m.values[k * 8 + 6], std::max(a, 1e-3), 1e-5);
      EXPECT_EQ(m.values[k * 8 + 6], m.values[k * 8 + 7]);  // no anisotropy map
      EXPECT_NEAR(s.normals[k].norm(), 1.0f, 1e-5f);
      EXPECT_NEAR(s.tangents[k].dot(s.normals[k]), 0.0f, 1e-5f);
    }
}

TEST(PbrImport, ResamplesAndHandlesSetsWithoutMetalness) {
  const PbrTextureSet set = PbrTextureSet::find_in(test::samples_dir() / "ambientcg" / "Bricks102");
  EXPECT_FALSE(set.metalness.has_value());
  PbrImportOptions options;
  options.width = 16;
  options.height = 8;
  options.pixel_pitch_mm = 0.5;
  const Svbrdf s = import_pbr(set, options);
  EXPECT_EQ(s.width, 16);
  EXPECT_EQ(s.height, 8);
  EXPECT_EQ(s.pixel_pitch_mm, 0.5);
  for (std::size_t k = 0; k < s.pixel_count(); ++k)
    EXPECT_NEAR(maps_of(s).values[k * 8 + 3], 0.04f, 1e-6f);  // dielectric f0
}

// Synthetic 2 x 1 maps with known values, to check the conventions exactly.
class SyntheticSet : public ::testing::Test {
 protected:
  void SetUp() override {
    write("color.png", cv::Mat(1, 2, CV_8UC3, cv::Scalar(255, 255, 255)));
    write("rough.png", cv::Mat(1, 2, CV_8UC1, cv::Scalar(128)));
    // Normal tilted towards +X and +Y: encoded (0.5 + 0.3, 0.5 + 0.3, ~1) in RGB.
    cv::Mat normal(1, 2, CV_8UC3);
    normal.setTo(cv::Scalar(255, 204, 204));  // BGR: z, y, x
    write("normal.png", normal);
    cv::Mat aniso(1, 2, CV_8UC1);
    aniso.at<unsigned char>(0, 0) = 255;  // a = +1
    aniso.at<unsigned char>(0, 1) = 128;  // a ~ 0
    write("aniso.png", aniso);
    write("tangent.png", cv::Mat(1, 2, CV_8UC3, cv::Scalar(128, 255, 128)));  // +Y
    set_.base_color = dir_ / "color.png";
    set_.roughness = dir_ / "rough.png";
    set_.normal = dir_ / "normal.png";
  }
  void write(const std::string& name, const cv::Mat& m) { cv::imwrite((dir_ / name).string(), m); }

  test::TempDir dir_;
  PbrTextureSet set_;
};

TEST_F(SyntheticSet, NormalConventionsDifferInY) {
  set_.convention = NormalConvention::OpenGL;
  const Svbrdf gl = import_pbr(set_, {});
  set_.convention = NormalConvention::DirectX;
  const Svbrdf dx = import_pbr(set_, {});
  EXPECT_GT(gl.normals[0].y(), 0.2f);
  EXPECT_NEAR(dx.normals[0].y(), -gl.normals[0].y(), 1e-6f);
  EXPECT_NEAR(dx.normals[0].x(), gl.normals[0].x(), 1e-6f);
}

TEST_F(SyntheticSet, AnisotropyAndTangentMaps) {
  set_.anisotropy = dir_ / "aniso.png";
  set_.tangent = dir_ / "tangent.png";
  const Svbrdf s = import_pbr(set_, {});
  const auto& v = maps_of(s).values;
  const double alpha = std::pow(128 / 255.0, 2);
  EXPECT_NEAR(v[6], 2 * alpha, 1e-5);  // a = 1: alpha_x = 2 alpha
  EXPECT_NEAR(v[7], 1e-3, 1e-6);       // alpha_y = 0, clamped to the model's minimum
  EXPECT_NEAR(v[8 + 6], v[8 + 7], 0.01);
  // The tangent follows +Y of the map, made orthogonal to the tilted normal.
  const Eigen::Vector3f n = s.normals[0];
  const Eigen::Vector3f expected = (Eigen::Vector3f::UnitY() - n.y() * n).normalized();
  EXPECT_GT(s.tangents[0].dot(expected), 0.9999f);
  EXPECT_NEAR(s.tangents[0].dot(n), 0.0f, 1e-6f);
}

TEST_F(SyntheticSet, ErrorsNameTheFile) {
  write("small.png", cv::Mat(1, 1, CV_8UC1, cv::Scalar(0)));
  set_.roughness = dir_ / "small.png";
  std::string e = test::error_of([&] { import_pbr(set_, {}); });
  EXPECT_NE(e.find("small.png: is 1 x 1, but the base colour map"), std::string::npos) << e;
  set_.roughness = dir_ / "absent.png";
  e = test::error_of([&] { import_pbr(set_, {}); });
  EXPECT_NE(e.find("absent.png: file not found"), std::string::npos) << e;
  e = test::error_of([&] { PbrTextureSet::find_in(dir_.path()); });
  EXPECT_NE(e.find("no base colour map"), std::string::npos) << e;
}

TEST(PbrImport, OptionsAreValidatedByField) {
  EXPECT_NO_THROW(PbrImportOptions{}.validate());
  EXPECT_NE(test::error_of([] { PbrImportOptions{5, 0}.validate(); }).find("both width and height"), std::string::npos);
  EXPECT_NE(test::error_of([] { PbrImportOptions{0, 0, -1.0}.validate(); }).find("pixel_pitch_mm"), std::string::npos);
  // The entry point checks them before opening any file.
  EXPECT_NE(test::error_of([] {
              import_pbr({}, PbrImportOptions{99999, 99999});
            }).find("at most 16384"),
            std::string::npos);
}

}  // namespace
}  // namespace biscale
