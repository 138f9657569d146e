#include <gtest/gtest.h>

#include "../common/test_util.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/svbrdf.hpp"

namespace fs = std::filesystem;

namespace biscale {
namespace {

// A random, valid SVBRDF of the anisotropic GGX model with tilted frames.
Svbrdf random_svbrdf(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Svbrdf s;
  s.width = w;
  s.height = h;
  s.pixel_pitch_mm = 0.7;
  SvbrdfParameterMaps maps;
  maps.model = &GgxMicrofacet::info();
  for (std::size_t k = 0; k < s.pixel_count(); ++k) {
    for (int c = 0; c < 6; ++c) maps.values.push_back(u(rng));
    maps.values.push_back(0.01f + u(rng));
    maps.values.push_back(0.01f + u(rng));
    const Vec3 n = test::random_upper(rng, 0.6);
    const ShadingFrame f = ShadingFrame::from_normal_tangent(n, Vec3(u(rng) - 0.5, u(rng) - 0.5, 0.1));
    s.normals.push_back(f.normal().cast<float>());
    s.tangents.push_back(f.tangent().cast<float>());
  }
  s.reflectance = std::move(maps);
  s.provenance = {{"source", "test"}};
  return s;
}

void expect_contains(const std::string& text, const std::string& part) {
  EXPECT_NE(text.find(part), std::string::npos) << "'" << text << "' does not contain '" << part << "'";
}

TEST(Svbrdf, ParameterMapRoundTripIsBitExact) {
  test::TempDir dir;
  const Svbrdf s = random_svbrdf(13, 7, 1);
  write_svbrdf(dir / "s", s);
  SvbrdfReport report;
  const Svbrdf back = read_svbrdf(dir / "s", &report);
  EXPECT_TRUE(report.warnings.empty());
  EXPECT_EQ(back.width, 13);
  EXPECT_EQ(back.height, 7);
  EXPECT_EQ(back.pixel_pitch_mm, 0.7);
  const auto& a = std::get<SvbrdfParameterMaps>(s.reflectance);
  const auto& b = std::get<SvbrdfParameterMaps>(back.reflectance);
  EXPECT_EQ(b.model, a.model);
  EXPECT_EQ(b.values, a.values);
  EXPECT_EQ(back.normals, s.normals);
  EXPECT_EQ(back.tangents, s.tangents);
  EXPECT_EQ(back.provenance, s.provenance);
  // The per-pixel BRDF and frame are those of Eq. 1.
  const RotatedBrdf r = back.rotated_brdf_at(3, 5);
  const Vec3 n = back.normals[5 * 13 + 3].cast<double>();
  EXPECT_NEAR((r.frame().normal() - n).norm(), 0.0, 1e-6);
  EXPECT_EQ(r.brdf().kind(), "microfacet-ggx");
}

TEST(Svbrdf, PaletteRoundTripCopiesMeasuredFiles) {
  test::TempDir dir;
  Svbrdf s = random_svbrdf(4, 3, 2);
  SvbrdfPalette pal;
  const std::string rgl = (test::samples_dir() / "rgl" / "paper_blue_rgb.bsdf").string();
  pal.specs = {{{"model", "lambertian"}, {"albedo", {0.5, 0.4, 0.3}}}, {{"model", "rgl"}, {"file", rgl}}};
  for (const auto& spec : pal.specs) pal.brdfs.push_back(brdf_from_json(spec, ".", "test"));
  for (std::size_t k = 0; k < s.pixel_count(); ++k) pal.index.push_back(std::uint32_t(k % 2));
  s.reflectance = pal;
  write_svbrdf(dir / "p", s);
  EXPECT_TRUE(fs::exists(dir / "p" / "palette" / "1_paper_blue_rgb.bsdf"));
  const Svbrdf back = read_svbrdf(dir / "p");
  const auto& b = std::get<SvbrdfPalette>(back.reflectance);
  EXPECT_EQ(b.index, pal.index);
  EXPECT_EQ(b.brdfs[1].kind(), "rgl");
  const Vec3 wi = from_spherical(0.4, 0.1), wo = from_spherical(0.5, 2.0);
  EXPECT_TRUE((back.brdf_at(1, 0).eval(wi, wo) == pal.brdfs[1].eval(wi, wo)).all());
  EXPECT_TRUE((back.brdf_at(0, 0).eval(wi, wo) == pal.brdfs[0].eval(wi, wo)).all());
  // Writing over an existing folder needs consent.
  expect_contains(test::error_of([&] { write_svbrdf(dir / "p", s); }), "already exists");
  EXPECT_NO_THROW(write_svbrdf(dir / "p", s, true));
}

class SvbrdfValidation : public ::testing::Test {
 protected:
  void SetUp() override {
    write_svbrdf(dir_ / "s", random_svbrdf(8, 6, 3));
    manifest_ = json_util::parse_file(dir_ / "s" / "svbrdf.json");
  }
  fs::path folder() const { return dir_ / "s"; }
  void save_manifest() { json_util::write_file(folder() / "svbrdf.json", manifest_); }
  std::string read_error() {
    return test::error_of([&] { read_svbrdf(folder()); });
  }
  // Rewrites one map with `edit` applied to its pixels.
  void edit_map(const std::string& name, const std::vector<std::string>& channels,
                const std::function<void(ImageF&)>& edit) {
    ImageF image = read_exr_float(folder() / name, channels);
    edit(image);
    write_exr(folder() / name, image, channels);
  }

  test::TempDir dir_;
  nlohmann::json manifest_;
};

TEST_F(SvbrdfValidation, WrongMapSize) {
  write_exr(folder() / "alpha_x.exr", ImageF(5, 6, 1, 0.3f), {"Y"});
  const std::string e = read_error();
  expect_contains(e, "alpha_x.exr");
  expect_contains(e, "image is 5 x 6, but svbrdf.json says 8 x 6");
}

TEST_F(SvbrdfValidation, NotANumber) {
  edit_map("kd.exr", {"R", "G", "B"}, [](ImageF& im) { im.at(2, 4, 1) = std::nanf(""); });
  const std::string e = read_error();
  expect_contains(e, "kd.exr");
  expect_contains(e, "pixel (2, 4)");
  expect_contains(e, "channel G is not finite");
}

TEST_F(SvbrdfValidation, ParameterOutOfRange) {
  edit_map("alpha_y.exr", {"Y"}, [](ImageF& im) { im.at(7, 1) = -0.5f; });
  const std::string e = read_error();
  expect_contains(e, "alpha_y.exr");
  expect_contains(e, "pixel (7, 1)");
  expect_contains(e, "alpha_y = -0.5 is outside");
}

TEST_F(SvbrdfValidation, NormalNotUnit) {
  edit_map("normal.exr", {"X", "Y", "Z"}, [](ImageF& im) { im.at(1, 2, 2) *= 0.5f; });
  const std::string e = read_error();
  expect_contains(e, "normal.exr");
  expect_contains(e, "pixel (1, 2)");
  expect_contains(e, "expected unit length");
}

TEST_F(SvbrdfValidation, NormalBelowTheSurface) {
  edit_map("normal.exr", {"X", "Y", "Z"},
           [](ImageF& im) { im.at(3, 3, 0) = 0.6f, im.at(3, 3, 1) = 0.0f, im.at(3, 3, 2) = -0.8f; });
  const std::string e = read_error();
  expect_contains(e, "pixel (3, 3)");
  expect_contains(e, "not in the upper hemisphere");
}

TEST_F(SvbrdfValidation, SlightlyOffTangentsAreRepairedWithAWarning) {
  const Svbrdf original = read_svbrdf(folder());
  const std::size_t k = 4 * 8 + 5;  // pixel (5, 4)
  edit_map("tangent.exr", {"X", "Y", "Z"}, [&](ImageF& im) {
    const Eigen::Vector3f t = (original.tangents[k] + 0.03f * original.normals[k]).normalized();
    for (int c = 0; c < 3; ++c) im.at(5, 4, c) = t[c];
  });
  SvbrdfReport report;
  const Svbrdf s = read_svbrdf(folder(), &report);
  ASSERT_EQ(report.warnings.size(), 1u);
  expect_contains(report.warnings[0], "tangent.exr: 1 tangents were not orthogonal");
  expect_contains(report.warnings[0], "pixel (5, 4)");
  EXPECT_NEAR(s.tangents[k].dot(s.normals[k]), 0.0f, 1e-6f);
  EXPECT_NEAR(s.tangents[k].norm(), 1.0f, 1e-6f);
  EXPECT_GT(s.tangents[k].dot(original.tangents[k]), 0.999f);
}

TEST_F(SvbrdfValidation, TangentAlongTheNormalIsAnError) {
  const Svbrdf original = read_svbrdf(folder());
  edit_map("tangent.exr", {"X", "Y", "Z"}, [&](ImageF& im) {
    for (int c = 0; c < 3; ++c) im.at(0, 5, c) = original.normals[5 * 8][c];
  });
  const std::string e = read_error();
  expect_contains(e, "tangent.exr: pixel (0, 5): tangent is not orthogonal to the normal");
}

TEST_F(SvbrdfValidation, MissingFileUnknownModelAndNewerVersion) {
  fs::remove(folder() / "f0.exr");
  std::string e = read_error();
  expect_contains(e, "f0.exr: file not found");

  write_svbrdf(folder(), random_svbrdf(8, 6, 3), true);
  manifest_["reflectance"]["model"] = "phong";
  save_manifest();
  e = read_error();
  expect_contains(e, "svbrdf.json: reflectance: unknown BRDF model 'phong'");

  manifest_["reflectance"]["model"] = "microfacet-ggx";
  manifest_["version"] = 7;
  save_manifest();
  expect_contains(read_error(), "version 7 is newer than this biscale");

  manifest_["version"] = 1;
  manifest_.erase("width");
  save_manifest();
  expect_contains(read_error(), "missing field 'width'");

  expect_contains(test::error_of([&] { read_svbrdf(dir_ / "nowhere"); }), "no such directory");
}

TEST_F(SvbrdfValidation, PaletteIndexOutOfRange) {
  Svbrdf s = random_svbrdf(3, 2, 4);
  SvbrdfPalette pal;
  pal.specs = {{{"model", "lambertian"}, {"albedo", 0.5}}};
  pal.brdfs = {brdf_from_json(pal.specs[0], ".", "test")};
  pal.index = {0, 0, 0, 0, 1, 0};
  s.reflectance = pal;
  const std::string e = test::error_of([&] { write_svbrdf(dir_ / "bad", s); });
  expect_contains(e, "palette_index.exr: pixel (1, 1): index 1 is past the palette's 1 entries");
  EXPECT_FALSE(fs::exists(dir_ / "bad"));  // nothing half-written
}

}  // namespace
}  // namespace biscale
