#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/shading_frame_mapping.hpp"
#include "biscale/mapping/whole_surface.hpp"

namespace biscale::mapping {
namespace {

using namespace test;
namespace fs = std::filesystem;

// A mapping whose every pixel has its own patch (`fields`), all with the
// weights of `material` and the same inks.
SvbrdfMappingResult mapping_of(const std::vector<HeightField>& fields,
                               const BiscalePatch& material = random_material(7)) {
  SvbrdfMappingResult r;
  for (std::size_t p = 0; p < fields.size(); ++p) {
    r.cluster_heights.push_back(fields[p]);
    r.clusters.label.push_back(std::uint32_t(p));
    r.clusters.representative.push_back(std::uint32_t(p));
    r.clusters.isotropic.push_back(false);
    PixelMapping m;
    m.cluster = std::uint32_t(p);
    m.weights = material.weights.transpose().reshaped();
    m.inks.assign(std::size_t(fields[p].facet_count()) * 4, 100);
    r.pixels.push_back(m);
  }
  return r;
}

HeightField raised(const HeightField& f, const Ramp& ramp, double by) {
  std::vector<double> h = f.heights();
  const int n = f.n();
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) h[std::size_t(j * (n + 1) + i)] += by + (i * ramp.x_mm + j * ramp.y_mm) / n;
  return {f.geometry(), h};
}

TEST(WholeSurface, PatchesOnOnePlaneTileWithoutChange) {
  // Six pixels of one tilted frame, each patch at its own level: tiling must
  // lift them onto one plane and keep every relief exactly.
  const HeightField base = random_material(3).field;
  const Ramp ramp = frame_ramp(base.geometry(), Vec3(0.2, -0.1, 1.0).normalized());
  std::vector<HeightField> fields;
  for (int p = 0; p < 6; ++p) fields.push_back(raised(base, ramp, 0.3 * p));
  const Surface s = tile_patches(mapping_of(fields), 3, 2, 4);
  ASSERT_EQ(s.columns(), 16);
  ASSERT_EQ(s.rows(), 11);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) {
      const HeightField f = s.patch_field(x, y), want = raised(base, ramp, 0.0);
      const double level = f.height(0, 0) - want.height(0, 0);
      EXPECT_NEAR(level, x * ramp.x_mm + y * ramp.y_mm, 1e-7) << x << ", " << y;
      for (int v = 0; v < int(f.heights().size()); ++v)
        EXPECT_NEAR(f.heights()[std::size_t(v)], want.heights()[std::size_t(v)] + level, 1e-7);  // float32, twice
    }
  const SurfaceLimitsReport limits = check_limits(s, ManufacturingLimits{});
  EXPECT_NEAR(limits.widest_relief_mm, base.max_height() - base.min_height(), 1e-7);
  EXPECT_EQ(limits.steep_facets, 0u);
}

TEST(WholeSurface, SharedVerticesTakeTheMeanOfTheirPatches) {
  // Two different periodic patches side by side: their shared edge's
  // vertices are the mean of both (after the offset that best joins them).
  const HeightField a = random_material(11).field, b = random_material(12).field;
  const Surface s = tile_patches(mapping_of({a, b}), 2, 1, 4);
  const int n = a.n();
  double gap = 0.0;
  for (int j = 0; j <= n; ++j) gap += (b.height(0, j) - a.height(n, j)) / (n + 1);
  for (int j = 0; j <= n; ++j) {                                     // within float32, the surface's precision
    EXPECT_NEAR(s.height_at(0, j), a.height(0, j), 1e-8);            // pixel 0 keeps its level
    EXPECT_NEAR(s.height_at(2 * n, j), b.height(n, j) - gap, 1e-8);  // pixel 1 lowered by the mean gap
    EXPECT_NEAR(s.height_at(n, j), 0.5 * (a.height(n, j) + b.height(0, j) - gap), 1e-8);
  }
}

Svbrdf uniform_svbrdf(int side) {
  Svbrdf s;
  s.width = s.height = side;
  SvbrdfParameterMaps maps{&analytic_model("microfacet-ggx"), {}};
  for (int p = 0; p < side * side; ++p)
    for (double v : {0.15, 0.10, 0.08, 0.5, 0.5, 0.5, 0.2, 0.2}) maps.values.push_back(float(v));
  s.reflectance = std::move(maps);
  s.normals.assign(std::size_t(side * side), Eigen::Vector3f::UnitZ());
  s.tangents.assign(std::size_t(side * side), Eigen::Vector3f::UnitX());
  return s;
}

TEST(WholeSurface, RealNeighboursOfAUniformSurfaceSeeItsPeriodicTiling) {
  // One rough periodic patch everywhere: the tiled surface is its periodic
  // tiling, so the centre pixel's error with its real neighbours (two on
  // each side) is the periodic patch's, computed by another path (the
  // periodic ray caster).
  BiscalePatch material = random_material(3);
  std::vector<double> rounded = material.field.heights();  // to the surface's float32
  for (double& h : rounded) h = double(float(h));
  material.field = HeightField(material.field.geometry(), rounded);
  const SvbrdfMappingResult mapped = mapping_of(std::vector<HeightField>(25, material.field), material);
  const Svbrdf svbrdf = uniform_svbrdf(5);
  Surface s = tile_patches(mapped, 5, 5, int(sample_gamut().data().channels.size()));
  const BrdfMappingOptions o = quick_options();
  const MappingDomains domains(o);
  WholeSurfaceOptions w;
  w.neighbours = 2;
  w.error_subdivisions = o.error_subdivisions;
  const SurfaceErrors e = refit_boundaries(s, svbrdf, sample_gamut(), domains.error, w);
  const BrdfSamples target = sample_brdf(svbrdf.brdf_at(2, 2), domains.error);
  const double periodic = patch_error(material, basis(), target, domains.error, o.error_subdivisions);
  std::printf(
      "centre pixel: periodic %.3f%%, real neighbours %.3f%%, boundary weights refit %.3f%%; corner pixel %.3f%%\n",
      100 * periodic, 100 * e.before[12], 100 * e.mapped[12], 100 * e.before[0]);
  EXPECT_NEAR(e.before[12], periodic, 1e-9);
  // (Printed may beat mapped here: the inks of interior facets are chosen
  // anew, their weights were held.)
  for (std::size_t p = 0; p < 25; ++p) EXPECT_LE(e.mapped[p], e.before[p] + 1e-12) << "pixel " << p;
  // A corner pixel has no neighbours beyond the print's edge: it loses the
  // shadows they would cast.
  EXPECT_GT(std::abs(e.before[0] - periodic), 1e-6);
}

TEST(WholeSurface, BoundaryRefitIsTheSameOnAnyThreads) {
  SvbrdfMappingOptions o;
  o.brdf = quick_options();
  Svbrdf svbrdf = uniform_svbrdf(3);
  auto& maps = std::get<SvbrdfParameterMaps>(svbrdf.reflectance);
  for (std::size_t p = 0; p < 9; ++p) maps.values[p * 8 + 6] = maps.values[p * 8 + 7] = float(0.1 + 0.05 * double(p));
  const SvbrdfMappingResult mapped = map_svbrdf(svbrdf, sample_gamut(), o);
  const MappingDomains domains(o.brdf);
  const fs::path dir = fs::temp_directory_path() / ("biscale_surface_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const auto run = [&](int threads, const fs::path& checkpoints) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    Surface s = tile_patches(mapped, 3, 3, int(sample_gamut().data().channels.size()));
    WholeSurfaceOptions w;
    w.error_subdivisions = o.brdf.error_subdivisions;
    w.block_pixels = 4;
    w.checkpoint_dir = checkpoints;
    const SurfaceErrors e = refit_boundaries(s, svbrdf, sample_gamut(), domains.error, w);
    return std::tuple(s.weights, s.inks, e.mapped, e.printed);
  };
  const auto a = run(2, dir);
  EXPECT_TRUE(a == run(1, {}));
  fs::remove(dir / "surface-1.bin");  // a resume that lost a block
  EXPECT_TRUE(a == run(1, dir));
  fs::resize_file(dir / "surface-0.bin", 12);
  EXPECT_THROW(run(1, dir), Error);
  fs::remove_all(dir);
  const auto& [weights, inks, mapped_errors, printed] = a;
  double before_mean = 0.0, after_mean = 0.0;  // stage 1's periodic errors, then on the surface
  for (double v : mapped_errors) after_mean += v / 9;
  for (const PixelMapping& p : mapped.pixels) before_mean += p.mapped_error / 9;
  std::printf("9 pixels: periodic (stage 1) mean %.2f%%, on the surface after the boundary refit %.2f%%\n",
              100 * before_mean, 100 * after_mean);
  Surface other = tile_patches(mapped, 3, 3, 4);
  EXPECT_THROW(refit_boundaries(other, uniform_svbrdf(4), sample_gamut(), domains.error, WholeSurfaceOptions{}), Error);
}

TEST(WholeSurface, SurfaceFilesRoundTripAndRefuseDisagreement) {
  SvbrdfMappingOptions o;
  o.brdf = quick_options();
  const std::vector<HeightField> fields{random_material(1).field, random_material(2).field, random_material(3).field,
                                        random_material(4).field};
  const SvbrdfMappingResult mapped = mapping_of(fields);
  const Surface s = tile_patches(mapped, 2, 2, 4);
  SurfaceErrors e;
  e.before = e.mapped = e.printed = {0.1, 0.2, 0.3, 0.4};
  const PatchesFile patches = surface_patches(s, e, mapped, o, sample_gamut().data().channels, {});
  const fs::path dir = fs::temp_directory_path() / ("biscale_surface_files_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  write_surface(dir, s, patches, {{"note", "test"}});
  const Surface back = read_surface(dir);
  EXPECT_EQ(back.heights, s.heights);
  EXPECT_EQ(back.inks, s.inks);
  ASSERT_EQ(back.weights.size(), s.weights.size());
  for (std::size_t k = 0; k < s.weights.size(); ++k) EXPECT_EQ(back.weights[k], double(float(s.weights[k])));
  // Heights that are not the patches' are refused, naming the pixel.
  ImageF heights = read_exr_float(dir / "heights.exr", {"Z"});
  heights.at(7, 3) += 0.01f;
  write_exr(dir / "heights.exr", heights, {"Z"});
  try {
    read_surface(dir);
    ADD_FAILURE() << "a surface whose heights disagree with its patches was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pixel 1,0"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace biscale::mapping
