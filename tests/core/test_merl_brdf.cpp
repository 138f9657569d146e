#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>
#include <random>

#include "../common/test_util.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/error.hpp"

namespace biscale {
namespace {

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}

// Writes a MERL file from an analytic BRDF with the test's own half/difference
// parameterization: each bin holds the value at its centre.
void write_merl(const std::filesystem::path& path, const CookTorrance& b) {
  constexpr int nh = 90, nd = 90, np = 180;
  const std::size_t n = std::size_t(nh) * nd * np;
  std::vector<double> data(3 * n);
  const double scale[3] = {1500.0, 1500.0 / 1.15, 1500.0 / 1.66};
  for (int ih = 0; ih < nh; ++ih)
    for (int id = 0; id < nd; ++id)
      for (int ip = 0; ip < np; ++ip) {
        const double th = std::pow((ih + 0.5) / nh, 2) * kPi / 2;
        const double td = (id + 0.5) / nd * kPi / 2, pd = (ip + 0.5) / np * kPi;
        const Vec3 h(std::sin(th), 0.0, std::cos(th));
        const Vec3 d(std::sin(td) * std::cos(pd), std::sin(td) * std::sin(pd), std::cos(td));
        // wi is d expressed in the frame whose z axis is h (rotation about y).
        const Vec3 wi(d.x() * std::cos(th) + d.z() * std::sin(th), d.y(), -d.x() * std::sin(th) + d.z() * std::cos(th));
        const Vec3 wo = 2.0 * wi.dot(h) * h - wi;
        const std::size_t k = std::size_t(ip) + std::size_t(id) * np + std::size_t(ih) * np * nd;
        const Rgb v = (wi.z() > 0 && wo.z() > 0) ? b.eval(wi, wo) : Rgb::Constant(-1.0);
        for (int c = 0; c < 3; ++c) data[k + c * n] = v[c] < 0 ? -1.0 : v[c] * scale[c];
      }
  std::ofstream out(path, std::ios::binary);
  const std::int32_t dims[3] = {nh, nd, np};
  out.write(reinterpret_cast<const char*>(dims), sizeof dims);
  out.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size() * sizeof(double)));
}

TEST(MerlBrdf, ReadsAFileWrittenFromAnAnalyticBrdf) {
  test::TempDir dir;
  const CookTorrance ct{Rgb(0.2, 0.1, 0.05), Rgb(0.5, 0.6, 0.7), 0.4, 0.9};
  write_merl(dir / "ct.binary", ct);
  const Brdf merl = load_brdf((dir / "ct.binary").string());
  EXPECT_EQ(merl.kind(), "merl");
  // At bin centres (any half-vector azimuth) the stored value comes back.
  std::mt19937 rng(13);
  std::uniform_int_distribution<int> uh(0, 89), ud(0, 89), up(0, 179);
  std::uniform_real_distribution<double> uphi(-kPi, kPi);
  int checked = 0;
  for (int k = 0; k < 3000; ++k) {
    const double th = std::pow((uh(rng) + 0.5) / 90, 2) * kPi / 2;
    const double td = (ud(rng) + 0.5) / 90 * kPi / 2, pd = (up(rng) + 0.5) / 180 * kPi;
    const Mat3 r = rotation_about(Vec3::UnitZ(), uphi(rng)) * rotation_about(Vec3::UnitY(), th);
    const Vec3 h = r.col(2);
    const Vec3 wi = r * from_spherical(td, pd);
    const Vec3 wo = 2.0 * wi.dot(h) * h - wi;
    if (wi.z() < 0.05 || wo.z() < 0.05) continue;
    ++checked;
    EXPECT_LT(test::rel_diff(merl.eval(wi, wo), ct.eval(wi, wo)), 1e-9);
  }
  EXPECT_GT(checked, 1000);
  // Anywhere else, nearest-bin lookup of a smooth BRDF stays close.
  std::vector<double> err;
  for (int k = 0; k < 3000; ++k) {
    const Vec3 wi = test::random_upper(rng, 0.1), wo = test::random_upper(rng, 0.1);
    err.push_back(test::rel_diff(merl.eval(wi, wo), ct.eval(wi, wo)));
  }
  std::printf("MERL nearest-bin lookup vs analytic source: median %.2f%%, 95th %.2f%%\n", 100 * percentile(err, 0.5),
              100 * percentile(err, 0.95));
  EXPECT_LT(percentile(err, 0.5), 0.03);
}

TEST(MerlBrdf, RejectsBrokenFiles) {
  test::TempDir dir;
  {
    std::ofstream out(dir / "short.binary", std::ios::binary);
    const std::int32_t dims[3] = {90, 90, 180};
    out.write(reinterpret_cast<const char*>(dims), sizeof dims);
  }
  EXPECT_NE(test::error_of([&] { MerlBrdf::read(dir / "short.binary"); }).find("truncated"), std::string::npos);
  {
    std::ofstream out(dir / "dims.binary", std::ios::binary);
    const std::int32_t dims[3] = {90, 90, 360};
    out.write(reinterpret_cast<const char*>(dims), sizeof dims);
  }
  EXPECT_NE(test::error_of([&] { MerlBrdf::read(dir / "dims.binary"); }).find("expected 90 x 90 x 180"),
            std::string::npos);
}

}  // namespace
}  // namespace biscale
