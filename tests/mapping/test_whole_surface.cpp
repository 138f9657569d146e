#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/shading_frame_mapping.hpp"
#include "biscale/mapping/svbrdf_mapping.hpp"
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
  w.brdf = o;
  w.max_sweeps = 0;  // the boundary weights alone
  const SurfaceErrors e = map_whole_surface(s, svbrdf, sample_gamut(), domains.error, w);
  EXPECT_TRUE(e.sweeps.empty());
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

// Pixels under different tilted frames and roughnesses, mapped through
// stages 1 and 2: their tiled patches do not meet, so their shared
// boundaries have somewhere to go.
struct FramedMapping {
  Svbrdf svbrdf;
  SvbrdfMappingResult mapped;
};

// 3 x 3 of them, mapped once for the tests that share them.
const FramedMapping& framed_mapping() {
  constexpr int side = 3;
  static const FramedMapping mapping = [] {
    FramedMapping f;
    f.svbrdf = uniform_svbrdf(side);
    auto& maps = std::get<SvbrdfParameterMaps>(f.svbrdf.reflectance);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int p = 0; p < side * side; ++p) {
      maps.values[std::size_t(p) * 8 + 6] = maps.values[std::size_t(p) * 8 + 7] = float(0.12 + 0.1 * (p % 3));
      // Normals tilted up to about 20 degrees.
      f.svbrdf.normals[std::size_t(p)] = Eigen::Vector3f(float(0.35 * u(rng)), float(0.35 * u(rng)), 1.0f).normalized();
    }
    SvbrdfMappingOptions o;
    o.brdf = quick_options();
    f.mapped = map_shading_frames(f.svbrdf, sample_gamut(), map_svbrdf(f.svbrdf, sample_gamut(), o), o);
    return f;
  }();
  return mapping;
}

WholeSurfaceOptions quick_surface() {
  WholeSurfaceOptions w;
  w.brdf = quick_options();
  return w;
}

double mean_of(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m += x / double(v.size());
  return m;
}

TEST(WholeSurface, SweepsMoveOnlyTheSharedBoundariesAndLowerTheError) {
  const FramedMapping& f = framed_mapping();
  const int channels = int(sample_gamut().data().channels.size());
  const MappingDomains domains(quick_options());
  const Surface tiled = tile_patches(f.mapped, 3, 3, channels);
  Surface plain = tiled, swept = tiled;
  WholeSurfaceOptions w = quick_surface();
  w.max_sweeps = 0;
  const SurfaceErrors without = map_whole_surface(plain, f.svbrdf, sample_gamut(), domains.error, w);
  const SurfaceErrors with = map_whole_surface(swept, f.svbrdf, sample_gamut(), domains.error, quick_surface());
  // The sweeps' own measure falls with every sweep kept.
  ASSERT_GE(with.sweeps.size(), 2u) << "no sweep lowered the error";
  for (std::size_t k = 1; k < with.sweeps.size(); ++k) EXPECT_LT(with.sweeps[k], with.sweeps[k - 1]);
  // The errors reported, on the whole error grid with every pixel's real
  // neighbours: the same before, lower after.
  EXPECT_EQ(with.before, without.before);
  std::printf(
      "9 framed pixels: tiled %.2f%%; boundary weights alone %.2f%% (printed %.2f%%); %zu sweeps (their "
      "directions %.2f%% to %.2f%%), then the boundary weights %.2f%% (printed %.2f%%)\n",
      100 * mean_of(with.before), 100 * mean_of(without.mapped), 100 * mean_of(without.printed), with.sweeps.size() - 1,
      100 * with.sweeps.front(), 100 * with.sweeps.back(), 100 * mean_of(with.mapped), 100 * mean_of(with.printed));
  EXPECT_LT(mean_of(with.mapped), mean_of(without.mapped));
  EXPECT_LT(mean_of(with.printed), mean_of(without.printed));
  // Only vertices on an edge between two patches moved; the patches'
  // interiors and the print's border are as tiled.
  const int n = tiled.geometry.n_h;
  std::size_t moved = 0;
  for (int j = 0; j < tiled.rows(); ++j)
    for (int i = 0; i < tiled.columns(); ++i) {
      const bool shared =
          (i % n == 0 || j % n == 0) && i > 0 && j > 0 && i < tiled.columns() - 1 && j < tiled.rows() - 1;
      if (!shared) {
        EXPECT_EQ(swept.height_at(i, j), tiled.height_at(i, j)) << "vertex " << i << ", " << j;
      }
      moved += swept.height_at(i, j) != tiled.height_at(i, j) ? 1 : 0;
    }
  EXPECT_GT(moved, 0u);
  // The limits hold wherever they held.
  const SurfaceLimitsReport before = check_limits(tiled, w.brdf.limits), after = check_limits(swept, w.brdf.limits);
  EXPECT_LE(after.steep_facets, before.steep_facets);
  EXPECT_LE(after.wide_patches, before.wide_patches);
  EXPECT_LE(after.steepest_rad, std::max(before.steepest_rad, w.brdf.limits.max_slope_rad) + 1e-9);
}

TEST(WholeSurface, SameResultOnAnyThreadsAndAfterAResume) {
  // With the sweeps: the same on any thread count, and after a resume from
  // any checkpoint, within the sweeps too.
  const FramedMapping& f = framed_mapping();
  const MappingDomains domains(quick_options());
  const fs::path dir = fs::temp_directory_path() / ("biscale_surface_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  struct Stop {};
  const auto run = [&](int threads, const fs::path& checkpoints, std::size_t stop_at_block = 0) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    Surface s = tile_patches(f.mapped, 3, 3, int(sample_gamut().data().channels.size()));
    WholeSurfaceOptions w = quick_surface();
    w.block_pixels = 4;
    w.checkpoint_dir = checkpoints;
    const SurfaceErrors e = map_whole_surface(s, f.svbrdf, sample_gamut(), domains.error, w,
                                              [&](SurfacePhase phase, int sweep, std::size_t done, std::size_t) {
                                                if (phase == SurfacePhase::sweep && sweep == 1 && done == stop_at_block)
                                                  throw Stop{};
                                              });
    return std::tuple(s.heights, s.weights, s.inks, e.before, e.mapped, e.printed, e.sweeps);
  };
  const auto a = run(2, {});
  EXPECT_GE(std::get<6>(a).size(), 2u);
  EXPECT_TRUE(a == run(1, {}));
  // Killed after the third block of the first sweep (blocks of four classes
  // done, the checkpoint at the class before), then resumed.
  EXPECT_THROW(run(2, dir, 3), Stop);
  EXPECT_TRUE(fs::exists(dir / "sweeps.bin"));
  EXPECT_TRUE(a == run(1, dir));
  fs::remove(dir / "surface-1.bin");  // a resume that lost a block
  EXPECT_TRUE(a == run(2, dir));
  fs::resize_file(dir / "surface-0.bin", 12);
  EXPECT_THROW(run(1, dir), Error);
  fs::resize_file(dir / "sweeps.bin", 30);
  EXPECT_THROW(run(1, dir), Error);
  fs::remove_all(dir);
  Surface other = tile_patches(f.mapped, 3, 3, 4);
  EXPECT_THROW(map_whole_surface(other, uniform_svbrdf(4), sample_gamut(), domains.error, quick_surface()), Error);
  WholeSurfaceOptions bad = quick_surface();
  bad.max_sweeps = -1;
  EXPECT_THROW(map_whole_surface(other, f.svbrdf, sample_gamut(), domains.error, bad), Error);
  bad = quick_surface();
  bad.brdf.error_grid = {5, 8};  // not the domain's
  EXPECT_THROW(map_whole_surface(other, f.svbrdf, sample_gamut(), domains.error, bad), Error);
  bad = quick_surface();
  bad.checkpoint_seconds = -1.0;
  EXPECT_THROW(map_whole_surface(other, f.svbrdf, sample_gamut(), domains.error, bad), Error);
}

// Within a block of pixels and within a class of 2 x 2 blocks, what is done
// is saved every checkpoint_seconds (here: as often as the work is looked
// at): a kill during either loses only the work since, and the resumed run
// ends as the uninterrupted one.
TEST(WholeSurface, AKillWithinABlockOrAClassLosesOnlyTheWorkSinceTheLastSave) {
  constexpr int side = 6;
  std::vector<HeightField> fields;
  for (int p = 0; p < side * side; ++p) fields.push_back(random_material(100 + std::uint64_t(p)).field);
  const SvbrdfMappingResult mapping = mapping_of(fields);
  const Svbrdf svbrdf = uniform_svbrdf(side);
  BrdfMappingOptions quick = quick_options();
  // What is checked is that a resume repeats the run, not its accuracy: the
  // weights solves may stop early.
  quick.weights_tolerance = 1e-6;
  const MappingDomains domains(quick);
  const fs::path dir = fs::temp_directory_path() / ("biscale_surface_saves_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  // One thread: pixels and blocks run 8 at a time between saves.
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  WholeSurfaceOptions w;
  w.brdf = quick;
  w.neighbours = 0;  // 4 classes of 2 x 2 blocks, 9 in the first
  w.max_sweeps = 1;
  w.block_pixels = 16;
  w.checkpoint_seconds = 0.0;
  struct Killed {};
  struct Seen {
    std::vector<std::size_t> tiled, refit;
    std::size_t sweep_blocks = 0;
  };
  // Killed at the `kill_at`th report of `kill_phase` (none: runs through).
  const auto run = [&](const fs::path& checkpoints, Seen* seen, SurfacePhase kill_phase, std::size_t kill_at) {
    Surface s = tile_patches(mapping, side, side, int(sample_gamut().data().channels.size()));
    WholeSurfaceOptions o = w;
    o.checkpoint_dir = checkpoints;
    std::size_t reports = 0;
    const SurfaceErrors e = map_whole_surface(s, svbrdf, sample_gamut(), domains.error, o,
                                              [&](SurfacePhase phase, int, std::size_t done, std::size_t) {
                                                if (seen && phase == SurfacePhase::tiled) seen->tiled.push_back(done);
                                                if (seen && phase == SurfacePhase::refit) seen->refit.push_back(done);
                                                if (seen && phase == SurfacePhase::sweep) ++seen->sweep_blocks;
                                                if (phase == kill_phase && ++reports == kill_at) throw Killed{};
                                              });
    return std::tuple(s.heights, s.weights, s.inks, e.before, e.mapped, e.printed, e.sweeps);
  };
  const auto a = run({}, nullptr, SurfacePhase::tiled, 0);
  ASSERT_EQ(std::get<6>(a).size(), 2u) << "the sweep must be kept for this test to show anything";

  // Killed at the 12th pixel: block 0's file holds its first 8.
  EXPECT_THROW(run(dir, nullptr, SurfacePhase::tiled, 12), Killed);
  ASSERT_TRUE(fs::exists(dir / "tiled-0.bin"));
  // Resumed, and killed at the 9th 2 x 2 block of the first class: the
  // sweeps' checkpoint holds the first 8.
  Seen second;
  EXPECT_THROW(run(dir, &second, SurfacePhase::sweep, 9), Killed);
  ASSERT_FALSE(second.tiled.empty());
  EXPECT_EQ(second.tiled.front(), 8u);  // the 8 loaded, then pixel 9 on
  EXPECT_EQ(second.tiled.back(), std::size_t(side * side));
  // Resumed, and killed at the 28th pixel of the boundary refit: block 0's
  // 16 pixels saved whole, block 1's first 8.
  Seen third;
  EXPECT_THROW(run(dir, &third, SurfacePhase::refit, 28), Killed);
  EXPECT_EQ(third.tiled, (std::vector<std::size_t>{16, 32, std::size_t(side * side)}));  // every block loaded
  const std::size_t blocks = std::size_t((side - 1) * (side - 1));
  EXPECT_EQ(third.sweep_blocks, blocks - 8);
  Seen last;
  EXPECT_TRUE(a == run(dir, &last, SurfacePhase::tiled, 0));
  ASSERT_GE(last.refit.size(), 2u);
  EXPECT_EQ(last.refit[0], 16u);       // block 0, loaded
  EXPECT_EQ(last.refit[1], 16u + 8u);  // block 1's first 8, loaded
  EXPECT_EQ(last.refit.size(), 2u + std::size_t(side * side) - 24u);
  EXPECT_EQ(last.sweep_blocks, 0u);
  fs::remove_all(dir);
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
