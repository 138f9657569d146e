#include <gtest/gtest.h>

#include <random>

#include "../common/test_util.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/rotated_brdf.hpp"

namespace biscale {
namespace {

// Plausible parameters of every analytic model, isotropic and anisotropic.
std::vector<Brdf> analytic_examples() {
  return {
      Lambertian{Rgb(0.8, 0.5, 0.2)},
      CookTorrance{Rgb(0.05, 0.1, 0.2), Rgb(0.9, 0.8, 0.7), 0.15, 0.95},
      CookTorrance{Rgb(0.3, 0.3, 0.3), Rgb(0.6, 0.6, 0.6), 0.5, 0.5},
      BeckmannMicrofacet{Rgb(0.1, 0.1, 0.1), Rgb(0.9, 0.8, 0.6), 0.1, 0.4},
      GgxMicrofacet{Rgb(0.04, 0.02, 0.0), Rgb(0.9, 0.85, 0.85), 0.3, 0.05},
      GgxMicrofacet{Rgb(0.0, 0.0, 0.0), Rgb(1.0, 1.0, 1.0), 0.6, 0.6},
      Ward{Rgb(0.2, 0.2, 0.2), Rgb(0.3, 0.3, 0.3), 0.15, 0.3},
  };
}

TEST(BrdfModels, AreReciprocal) {
  std::mt19937 rng(5);
  for (const Brdf& b : analytic_examples())
    for (int k = 0; k < 2000; ++k) {
      const Vec3 wi = test::random_upper(rng, 0.01), wo = test::random_upper(rng, 0.01);
      EXPECT_LT(test::rel_diff(b.eval(wi, wo), b.eval(wo, wi)), 1e-12) << b.kind();
    }
}

TEST(BrdfModels, AreNonNegativeAndZeroBelowTheHorizon) {
  std::mt19937 rng(6);
  for (const Brdf& b : analytic_examples())
    for (int k = 0; k < 500; ++k) {
      const Vec3 wi = test::random_upper(rng, 0.0), wo = test::random_upper(rng, 0.0);
      EXPECT_TRUE((b.eval(wi, wo) >= 0.0).all()) << b.kind();
      EXPECT_TRUE((b.eval(Vec3(wi.x(), wi.y(), -wi.z()), wo) == 0.0).all()) << b.kind();
      EXPECT_TRUE((b.eval(wi, Vec3(wo.x(), wo.y(), -wo.z())) == 0.0).all()) << b.kind();
    }
}

TEST(BrdfModels, DirectionalAlbedoAtMostOne) {
  for (const Brdf& b : analytic_examples())
    for (double theta_o : {0.0, 0.6, 1.1, 1.4}) {
      const Rgb a = test::directional_albedo(b, from_spherical(theta_o, 0.3), 400, 800);
      EXPECT_LE(a.maxCoeff(), 1.0) << b.kind() << " theta_o " << theta_o << " albedo " << a.transpose();
      EXPECT_GT(a.minCoeff(), 0.0) << b.kind();
    }
  // Lambertian albedo is its parameter.
  const Rgb a = test::directional_albedo(Lambertian{Rgb(0.8, 0.5, 0.2)}, Vec3::UnitZ(), 400, 800);
  EXPECT_NEAR(a[0], 0.8, 1e-4);
  EXPECT_NEAR(a[2], 0.2, 1e-4);
}

TEST(BrdfModels, IsotropicModelsIgnoreACommonAzimuthRotation) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uphi(0.0, 2 * kPi);
  for (const Brdf& b : analytic_examples()) {
    if (!b.isotropic()) continue;
    for (int k = 0; k < 500; ++k) {
      const Vec3 wi = test::random_upper(rng), wo = test::random_upper(rng);
      const Mat3 r = rotation_about(Vec3::UnitZ(), uphi(rng));
      EXPECT_LT(test::rel_diff(b.eval(r * wi, r * wo), b.eval(wi, wo)), 1e-10) << b.kind();
    }
  }
}

TEST(BrdfModels, AnisotropyFollowsTheTangent) {
  // Turning the frame by 90 degrees about the normal swaps alpha_x and alpha_y.
  const Mat3 r = rotation_about(Vec3::UnitZ(), kPi / 2);
  std::mt19937 rng(8);
  const BeckmannMicrofacet a{Rgb(0.1, 0.1, 0.1), Rgb(0.9, 0.9, 0.9), 0.1, 0.4};
  const BeckmannMicrofacet b{Rgb(0.1, 0.1, 0.1), Rgb(0.9, 0.9, 0.9), 0.4, 0.1};
  const Ward wa{Rgb(0.1, 0.1, 0.1), Rgb(0.3, 0.3, 0.3), 0.1, 0.4};
  const Ward wb{Rgb(0.1, 0.1, 0.1), Rgb(0.3, 0.3, 0.3), 0.4, 0.1};
  for (int k = 0; k < 500; ++k) {
    const Vec3 wi = test::random_upper(rng), wo = test::random_upper(rng);
    EXPECT_LT(test::rel_diff(a.eval(r * wi, r * wo), b.eval(wi, wo)), 1e-10);
    EXPECT_LT(test::rel_diff(wa.eval(r * wi, r * wo), wb.eval(wi, wo)), 1e-10);
  }
}

TEST(BrdfModels, CookTorranceMatchesItsFormulaByHand) {
  // theta_i = theta_o = 30 degrees in the plane of incidence, mirror
  // configuration: h = n, D = 1 / (pi a^2), G = 1, F = f0 + (1 - f0)(1 - cos 30)^5.
  const CookTorrance ct{Rgb(0.1, 0.2, 0.3), Rgb(0.5, 0.5, 0.5), 0.2, 0.8};
  const double t = kPi / 6;
  const Rgb rho = ct.eval(from_spherical(t, 0.0), from_spherical(t, kPi));
  const double f = 0.8 + 0.2 * std::pow(1.0 - std::cos(t), 5);
  const double spec = 0.5 * (1.0 / (kPi * 0.04)) * f / (4.0 * std::cos(t) * std::cos(t));
  EXPECT_NEAR(rho[0], 0.1 / kPi + spec, 1e-12);
  EXPECT_NEAR(rho[2], 0.3 / kPi + spec, 1e-12);
}

TEST(RotatedBrdf, EqualsTheUnrotatedBrdfInTheRotatedFrame) {
  std::mt19937 rng(9);
  for (const Brdf& b : analytic_examples())
    for (int k = 0; k < 200; ++k) {
      const ShadingFrame f =
          ShadingFrame::from_normal_tangent(test::random_upper(rng, 0.5), test::random_upper(rng, -1));
      const RotatedBrdf rb(b, f);
      const Vec3 wi = test::random_upper(rng), wo = test::random_upper(rng);
      // Directions given in the local frame, mapped to the world by the frame.
      const Vec3 gi = f.to_world(wi), go = f.to_world(wo);
      EXPECT_LT(test::rel_diff(rb.eval(gi, go), b.eval(wi, wo)), 1e-12) << b.kind();
      EXPECT_LT(test::rel_diff(rb.eval_cosine(gi, go), b.eval(wi, wo) * wi.z()), 1e-12) << b.kind();
    }
}

TEST(BrdfSpec, EveryAnalyticModelRoundTripsThroughItsSpec) {
  // analytic_to_json writes what brdf_from_json reads: the same model, the
  // same values, and so the same BRDF everywhere.
  std::mt19937 rng(4);
  for (const Brdf& b : analytic_examples()) {
    const nlohmann::json spec = analytic_to_json(b);
    const Brdf back = brdf_from_json(json_util::parse_text(spec.dump(), "spec"), ".", "spec");
    EXPECT_EQ(back.kind(), b.kind());
    EXPECT_EQ(analytic_to_json(back), spec);
    for (int k = 0; k < 50; ++k) {
      const Vec3 wi = test::random_upper(rng), wo = test::random_upper(rng);
      EXPECT_TRUE((back.eval(wi, wo) == b.eval(wi, wo)).all()) << spec.dump();
    }
  }
}

TEST(BrdfSpec, ParsesEveryAnalyticModelAndRejectsBadFields) {
  const auto ct = load_brdf(R"({"model":"cook-torrance","kd":[0.1,0.2,0.3],"ks":0.5,"alpha":0.2,"f0":0.9})");
  EXPECT_EQ(ct.kind(), "cook-torrance");
  EXPECT_NEAR(std::get<CookTorrance>(ct.model()).kd[2], 0.3, 1e-15);
  EXPECT_NEAR(std::get<CookTorrance>(ct.model()).ks[1], 0.5, 1e-15);
  for (const ModelInfo* m : analytic_models()) {
    nlohmann::json spec{{"model", std::string(m->name)}};
    for (const ParamInfo& p : m->params) spec[std::string(p.name)] = 0.5 * (p.min + std::min(p.max, 1.0));
    EXPECT_EQ(brdf_from_json(spec, ".", "test").kind(), m->name);
  }
  auto message = [](const std::string& spec) { return test::error_of([&] { load_brdf(spec); }); };
  EXPECT_NE(message(R"({"model":"phong"})").find("unknown BRDF model 'phong'"), std::string::npos);
  EXPECT_NE(message(R"({"model":"lambertian"})").find("missing field 'albedo'"), std::string::npos);
  EXPECT_NE(message(R"({"model":"lambertian","albedo":[1,2]})").find("'albedo'"), std::string::npos);
  EXPECT_NE(message(R"({"model":"cook-torrance","kd":0.1,"ks":0.5,"alpha":-1,"f0":0.9})").find("alpha = -1 is outside"),
            std::string::npos);
  EXPECT_NE(message(R"({"model":"lambertian","albedo":0.5,"colour":1})").find("unknown field 'colour'"),
            std::string::npos);
  EXPECT_NE(message("{not json").find("invalid JSON"), std::string::npos);
  EXPECT_NE(message("nothing.txt").find("cannot tell the BRDF format"), std::string::npos);
  EXPECT_NE(message("missing.bsdf").find("missing.bsdf: cannot open file"), std::string::npos);
}

}  // namespace
}  // namespace biscale
