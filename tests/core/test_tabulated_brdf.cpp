#include <gtest/gtest.h>

#include "../common/test_util.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/tabulated_brdf.hpp"

namespace biscale {
namespace {

TEST(TabulatedBrdf, ReproducesItsSourceWithinOnePercent) {
  // A glossy source baked on a 16 x 160 grid, compared with the source on the
  // paper's 10 x 40 domain, whose sample positions all differ from the
  // table's. The error is dominated by near-grazing mirror configurations,
  // where lobes are narrow in phi: tables need many more phi than theta samples.
  const GgxMicrofacet source{Rgb(0.2, 0.3, 0.4), Rgb(0.6, 0.5, 0.4), 0.5, 0.5};
  const ThetaPhiGrid grid{16, 160};
  const TabulatedBrdf table =
      TabulatedBrdf::bake([&](const Vec3& i, const Vec3& o) { return source.eval(i, o); }, grid, grid);
  const Brdf tab = table;
  const double e = relative_brdf_error(Brdf(source), tab, AngularDomain::paper());
  std::printf("baked 16x160 GGX (alpha 0.5) vs source on the 10x40 domain: %.3f%%\n", 100 * e);
  EXPECT_LT(e, 0.01);
}

TEST(TabulatedBrdf, IsExactAtItsSamplesAndReciprocal) {
  const GgxMicrofacet source{Rgb(0.1, 0.1, 0.1), Rgb(0.9, 0.9, 0.9), 0.2, 0.5};
  const ThetaPhiGrid grid{6, 24};
  const TabulatedBrdf t =
      TabulatedBrdf::bake([&](const Vec3& i, const Vec3& o) { return source.eval(i, o); }, grid, grid);
  for (int o = 0; o < grid.size(); o += 7)
    for (int i = 0; i < grid.size(); i += 5) {
      const Vec3 wi = grid.direction(i), wo = grid.direction(o);
      EXPECT_LT(test::rel_diff(t.eval(wi, wo), source.eval(wi, wo)), 1e-6);
    }
  std::mt19937 rng(10);
  for (int k = 0; k < 500; ++k) {
    const Vec3 wi = test::random_upper(rng), wo = test::random_upper(rng);
    EXPECT_LT(test::rel_diff(t.eval(wi, wo), t.eval(wo, wi)), 1e-6);
  }
}

TEST(TabulatedBrdf, FileRoundTripIsExact) {
  test::TempDir dir;
  const Ward source{Rgb(0.1, 0.2, 0.3), Rgb(0.2, 0.2, 0.2), 0.2, 0.3};
  const ThetaPhiGrid gi{5, 20}, go{4, 12};
  const TabulatedBrdf t = TabulatedBrdf::bake([&](const Vec3& i, const Vec3& o) { return source.eval(i, o); }, gi, go);
  t.write(dir / "ward.exr");
  const TabulatedBrdf back = TabulatedBrdf::read(dir / "ward.exr");
  EXPECT_EQ(back.incident_grid(), gi);
  EXPECT_EQ(back.outgoing_grid(), go);
  ASSERT_EQ(back.values().size(), t.values().size());
  for (std::size_t k = 0; k < t.values().size(); ++k) EXPECT_TRUE((back.values()[k] == t.values()[k]).all());
}

TEST(TabulatedBrdf, RejectsBadTables) {
  EXPECT_THROW(TabulatedBrdf(ThetaPhiGrid{2, 4}, ThetaPhiGrid{2, 4}, std::vector<Eigen::Array3f>(10)), Error);
  std::vector<Eigen::Array3f> v(64, Eigen::Array3f::Zero());
  v[3] = Eigen::Array3f(-1, 0, 0);
  EXPECT_THROW(TabulatedBrdf(ThetaPhiGrid{2, 4}, ThetaPhiGrid{2, 4}, v), Error);
}

}  // namespace
}  // namespace biscale
