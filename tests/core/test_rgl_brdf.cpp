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

const char* kRglFiles[] = {"satin_purple_rgb.bsdf", "paper_blue_rgb.bsdf"};

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}

TEST(RglBrdf, ReadsTheBundledFilesWithPlausibleValues) {
  for (const char* name : kRglFiles) {
    const RglBrdf rgl = RglBrdf::read(test::samples_dir() / "rgl" / name);
    EXPECT_FALSE(rgl.description().empty());
    const Brdf b = rgl;
    std::mt19937 rng(11);
    std::vector<double> asym;
    for (int k = 0; k < 3000; ++k) {
      const Vec3 wi = test::random_upper(rng, 0.1), wo = test::random_upper(rng, 0.1);
      const Rgb f = b.eval(wi, wo), r = b.eval(wo, wi);
      ASSERT_TRUE(f.allFinite()) << name;
      ASSERT_TRUE((f >= 0.0).all()) << name;
      asym.push_back(test::rel_diff(f, r));
    }
    const double med = percentile(asym, 0.5), p90 = percentile(asym, 0.9);
    std::printf("%s (%s): reciprocity |f(i,o) - f(o,i)| / max: median %.2f%%, 90th percentile %.2f%%\n", name,
                rgl.description().c_str(), 100 * med, 100 * p90);
    // The format samples only 8 incident elevations and interpolates linearly
    // between them, so swapping wi and wo is exact only up to that: about 3.5%
    // median and 15% at the 90th percentile for both files.
    EXPECT_LT(med, 0.06) << name;
    EXPECT_LT(p90, 0.20) << name;
    for (double theta_o : {0.0, 0.5, 1.0}) {
      const Rgb a = test::directional_albedo(b, from_spherical(theta_o, 0.0), 90, 180);
      std::printf("  albedo at theta_o = %.1f: %.3f %.3f %.3f\n", theta_o, a[0], a[1], a[2]);
      EXPECT_LT(a.maxCoeff(), 1.0) << name;
      EXPECT_GT(a.minCoeff(), 0.005) << name;
    }
  }
}

TEST(RglBrdf, IsIsotropic) {
  const Brdf b = RglBrdf::read(test::samples_dir() / "rgl" / kRglFiles[0]);
  std::mt19937 rng(12);
  for (int k = 0; k < 300; ++k) {
    const Vec3 wi = test::random_upper(rng, 0.1), wo = test::random_upper(rng, 0.1);
    const Mat3 r = rotation_about(Vec3::UnitZ(), 0.1 + k);
    EXPECT_LT(test::rel_diff(b.eval(r * wi, r * wo), b.eval(wi, wo)), 1e-4);
  }
}

TEST(RglBrdf, RejectsBrokenFiles) {
  test::TempDir dir;
  const std::string good = read_text_file(test::samples_dir() / "rgl" / kRglFiles[0]);
  auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return dir / name;
  };
  std::string bad_magic = good;
  bad_magic[0] = 'X';
  EXPECT_NE(test::error_of([&] { RglBrdf::read(write("magic.bsdf", bad_magic)); }).find("not an RGL tensor file"),
            std::string::npos);
  std::string bad_version = good;
  bad_version[12] = 2;
  EXPECT_NE(
      test::error_of([&] { RglBrdf::read(write("version.bsdf", bad_version)); }).find("version 2.0 is not supported"),
      std::string::npos);
  EXPECT_NE(
      test::error_of([&] { RglBrdf::read(write("short.bsdf", good.substr(0, good.size() / 2))); }).find("truncated"),
      std::string::npos);
  std::string no_rgb = good;
  const std::size_t at = no_rgb.find(std::string("\x03\x00rgb", 5));
  ASSERT_NE(at, std::string::npos);
  no_rgb[at + 4] = 'x';
  EXPECT_NE(test::error_of([&] { RglBrdf::read(write("norgb.bsdf", no_rgb)); }).find("missing field 'rgb'"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { RglBrdf::read(dir / "absent.bsdf"); }).find("cannot open file"), std::string::npos);
}

// Where a field's header entries sit in a tensor file (walked here
// independently of the reader): its offset and each shape extent.
struct FieldHeader {
  std::size_t offset_at = 0;
  std::vector<std::size_t> extent_at;
};

std::map<std::string, FieldHeader> field_headers(const std::string& bytes) {
  std::size_t pos = 14;
  const auto take = [&](std::size_t n) {
    std::uint64_t v = 0;
    std::memcpy(&v, bytes.data() + pos, n);
    pos += n;
    return v;
  };
  std::map<std::string, FieldHeader> out;
  for (std::uint64_t f = 0, count = take(4); f < count; ++f) {
    const std::size_t name_len = take(2);
    const std::string name = bytes.substr(pos, name_len);
    pos += name_len;
    const std::uint64_t ndim = take(2);
    pos += 1;  // dtype
    FieldHeader& h = out[name];
    h.offset_at = pos;
    pos += 8;
    for (std::uint64_t d = 0; d < ndim; ++d, pos += 8) h.extent_at.push_back(pos);
  }
  return out;
}

void put_u64(std::string& bytes, std::size_t at, std::uint64_t v) { std::memcpy(bytes.data() + at, &v, 8); }

// Damaged headers that once crashed the reader (issue 18): each is refused
// with an error naming the file, or read into a BRDF whose values are finite.
TEST(RglBrdf, DamagedHeadersAreRefusedOrHarmless) {
  test::TempDir dir;
  const std::string good = read_text_file(test::samples_dir() / "rgl" / kRglFiles[0]);
  const auto fields = field_headers(good);
  for (const char* name : {"theta_i", "phi_i", "vndf", "rgb", "ndf"}) ASSERT_TRUE(fields.count(name)) << name;
  const auto refused = [&](const std::string& what, const std::string& bytes, const std::string& expected) {
    const std::filesystem::path path = dir / (what + ".bsdf");
    std::ofstream(path, std::ios::binary) << bytes;
    const std::string e = test::error_of([&] { RglBrdf::read(path); });
    EXPECT_NE(e.find(path.string()), std::string::npos) << what << ": " << e;
    EXPECT_NE(e.find(expected), std::string::npos) << what << ": " << e;
  };
  for (const char* name : {"theta_i", "phi_i"}) {
    std::string empty = good;
    put_u64(empty, fields.at(name).extent_at[0], 0);
    refused(std::string("empty_") + name, empty, std::string("'") + name + "' is empty");
  }
  // No phi_i samples, and tables shaped to match: nothing to interpolate.
  std::string none = good;
  for (const char* name : {"phi_i", "vndf", "rgb"}) put_u64(none, fields.at(name).extent_at[0], 0);
  refused("no_phi", none, "is empty");
  // Extents whose product wraps around 64 bits (2^28 to the fifth is 2^140).
  std::string wrap = good;
  for (std::size_t at : fields.at("rgb").extent_at) put_u64(wrap, at, std::uint64_t(1) << 28);
  refused("wrap", wrap, "is larger than the file");
  std::string zero = good;
  put_u64(zero, fields.at("ndf").extent_at[0], 0);
  refused("zero_extent", zero, "'ndf' is empty");
  // Offsets moved by a few bytes read other bytes as floats: refused for
  // values no table may hold, or harmless.
  for (int shift : {2, 1, -2, 3}) {
    std::string moved = good;
    std::uint64_t offset = 0;
    std::memcpy(&offset, good.data() + fields.at("vndf").offset_at, 8);
    put_u64(moved, fields.at("vndf").offset_at, offset + std::uint64_t(std::int64_t(shift)));
    const std::filesystem::path path = dir / ("shift" + std::to_string(shift) + ".bsdf");
    std::ofstream(path, std::ios::binary) << moved;
    try {
      const RglBrdf b = RglBrdf::read(path);
      std::mt19937 rng(7);
      for (int k = 0; k < 200; ++k)
        EXPECT_TRUE(b.eval(test::random_upper(rng, 0.05), test::random_upper(rng, 0.05)).isFinite().all());
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace biscale
