#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "../common/mapping_fixtures.hpp"
#include "../common/test_util.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/brdf_clusters.hpp"
#include "biscale/mapping/patches_file.hpp"
#include "biscale/mapping/shading_frame_mapping.hpp"
#include "biscale/mapping/svbrdf_mapping.hpp"

namespace biscale::mapping {
namespace {

using namespace test;
namespace fs = std::filesystem;

struct GgxPixel {
  Rgb kd;
  double alpha_x, alpha_y;
};

Svbrdf svbrdf_of(int width, const std::vector<GgxPixel>& pixels) {
  Svbrdf s;
  s.width = width;
  s.height = int(pixels.size()) / width;
  SvbrdfParameterMaps maps{&analytic_model("microfacet-ggx"), {}};
  for (const GgxPixel& p : pixels)
    for (double v : {p.kd[0], p.kd[1], p.kd[2], 0.5, 0.5, 0.5, p.alpha_x, p.alpha_y}) maps.values.push_back(float(v));
  s.reflectance = std::move(maps);
  s.normals.assign(pixels.size(), Eigen::Vector3f::UnitZ());
  s.tangents.assign(pixels.size(), Eigen::Vector3f::UnitX());
  return s;
}

// Two lobe shapes in hues of about equal luminance, and one anisotropic pixel.
Svbrdf small_svbrdf() {
  return svbrdf_of(4, {{Rgb(0.20, 0.10, 0.05), 0.15, 0.15},
                       {Rgb(0.05, 0.11, 0.20), 0.15, 0.15},
                       {Rgb(0.12, 0.10, 0.10), 0.15, 0.15},
                       {Rgb(0.20, 0.10, 0.05), 0.45, 0.45},
                       {Rgb(0.05, 0.11, 0.20), 0.45, 0.45},
                       {Rgb(0.12, 0.10, 0.10), 0.45, 0.45},
                       {Rgb(0.12, 0.10, 0.10), 0.10, 0.40},
                       {Rgb(0.11, 0.10, 0.10), 0.45, 0.45}});
}

SvbrdfMappingOptions small_options() {
  SvbrdfMappingOptions o;
  o.brdf = quick_options();
  o.block_pixels = 2;
  return o;
}

TEST(SvbrdfMapping, ClustersByLobeShapeNotColour) {
  const ShapeClusters c = cluster_by_shape(small_svbrdf(), small_options());
  ASSERT_EQ(c.representative.size(), 3u);
  EXPECT_EQ(c.label, (std::vector<std::uint32_t>{0, 0, 0, 1, 1, 1, 2, 1}));
  EXPECT_EQ(c.representative, (std::vector<std::uint32_t>{0, 3, 6}));
  EXPECT_EQ(c.isotropic, (std::vector<bool>{true, true, false}));
  SvbrdfMappingOptions tight = small_options();
  tight.shape_tolerance = 1e-4;
  EXPECT_GE(cluster_by_shape(small_svbrdf(), tight).representative.size(), 7u);
}

bool same(const SvbrdfMappingResult& a, const SvbrdfMappingResult& b) {
  if (a.pixels.size() != b.pixels.size() || a.clusters.label != b.clusters.label) return false;
  for (std::size_t c = 0; c < a.cluster_heights.size(); ++c)
    if (a.cluster_heights[c].heights() != b.cluster_heights[c].heights() ||
        a.cluster_heights[c].diagonals() != b.cluster_heights[c].diagonals())
      return false;
  for (std::size_t p = 0; p < a.pixels.size(); ++p) {
    const PixelMapping &x = a.pixels[p], &y = b.pixels[p];
    if (x.weights != y.weights || x.inks != y.inks || x.own_heights != y.own_heights ||
        x.mapped_error != y.mapped_error || x.printed_error != y.printed_error)
      return false;
  }
  return true;
}

TEST(SvbrdfMapping, SameResultOnAnyThreadsAndAfterAResume) {
  const Svbrdf s = small_svbrdf();
  SvbrdfMappingOptions o = small_options();
  o.height_margin = 0.0;  // every member whose refit is worse tries its own heights
  const fs::path dir = fs::temp_directory_path() / ("biscale_svbrdf_mapping_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  o.checkpoint_dir = dir;
  const auto run = [&](int threads) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    return map_svbrdf(s, sample_gamut(), o);
  };
  const SvbrdfMappingResult a = run(2);
  const Eigen::Index terms = Eigen::Index(basis().size());
  for (const PixelMapping& p : a.pixels) {
    EXPECT_TRUE(std::isfinite(p.mapped_error) && p.mapped_error > 0.0);
    // Printing can only lose, up to the weights solver's stop: mapped weights
    // end within the weights tolerance of their optimum, and a printed patch
    // may land nearer it.
    EXPECT_GE(p.printed_error, p.mapped_error - 1e-7);
    EXPECT_EQ(p.inks.size(), std::size_t(quick_options().geometry.n_h * quick_options().geometry.n_h * 2 * 4));
    for (Eigen::Index f = 0; f < p.weights.size() / terms; ++f) {
      EXPECT_GE(p.weights.segment(f * terms, terms).minCoeff(), -1e-12);
      EXPECT_LE(p.weights.segment(f * terms, terms).sum(), 1.0 + 1e-9);
    }
  }
  std::printf("8 pixels, %zu clusters: %zu tried height rounds, %zu kept them\n", a.cluster_heights.size(),
              a.height_refits, a.own_heights);
  // A "killed" run: some of its work lost, the rest resumed from the checkpoints.
  fs::remove(dir / "rep-1.bin");
  fs::remove(dir / "block-0-1.bin");
  fs::remove(dir / "block-2-0.bin");
  const SvbrdfMappingResult resumed = run(1);
  EXPECT_TRUE(same(a, resumed));
  o.checkpoint_dir.clear();
  EXPECT_TRUE(same(a, run(1)));
  // A damaged checkpoint is an error naming it, not a crash.
  o.checkpoint_dir = dir;
  const std::string cut = "block-1-0.bin";
  fs::resize_file(dir / cut, 10);
  try {
    run(2);
    ADD_FAILURE() << "a truncated checkpoint was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(cut), std::string::npos) << e.what();
  }
  fs::remove_all(dir);

  // The patches file round-trips, and refuses damage.
  const PatchesFile file = patches_from(a, s.width, s.height, o, sample_gamut().data().channels, int(terms), {});
  const fs::path path = fs::temp_directory_path() / ("biscale_patches_" + std::to_string(::getpid()) + ".bin");
  write_patches(path, file);
  const PatchesFile back = read_patches(path);
  EXPECT_EQ(back.patch_of, file.patch_of);
  EXPECT_EQ(back.weights, file.weights);
  EXPECT_EQ(back.inks, file.inks);
  EXPECT_EQ(back.printed_error, file.printed_error);
  ASSERT_EQ(back.patches.size(), file.patches.size());
  EXPECT_EQ(back.patches.back().heights(), file.patches.back().heights());
  std::string bytes = read_text_file(path);
  bytes[bytes.size() / 2] ^= 1;
  write_text_atomically(path, bytes);
  EXPECT_THROW(read_patches(path), Error);
  write_text_atomically(path, bytes.substr(0, 40));
  EXPECT_THROW(read_patches(path), Error);
  fs::remove(path);
}

// A block's height rounds save the members done every checkpoint_seconds
// (here: after every chunk of them): a kill during them loses only the
// rounds since, and the resumed run ends as the uninterrupted one.
TEST(SvbrdfMapping, AKillDuringABlocksHeightRoundsLosesOnlyTheRoundsSinceTheLastSave) {
  std::vector<GgxPixel> pixels;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.02, 0.3);
  for (int p = 0; p < 28; ++p) pixels.push_back({Rgb(u(rng), u(rng), u(rng)), 0.3, 0.3});
  const Svbrdf s = svbrdf_of(7, pixels);
  SvbrdfMappingOptions o = small_options();
  o.shape_tolerance = 2.0;  // one cluster
  o.height_margin = 0.0;    // every member whose refit is worse than the representative's tries
  o.height_probes = 1000;
  o.member_rounds = 1;  // a member's height round reports (1, 1), a representative's (r, max_rounds)
  o.block_pixels = 64;
  o.checkpoint_seconds = 0.0;
  // What is checked is that a resume repeats the run, not its accuracy: the
  // weights solves may stop early.
  o.brdf.weights_tolerance = o.refit_tolerance = 1e-6;
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);  // 8 rounds per chunk
  struct Killed {};
  const auto run = [&](const fs::path& checkpoints, std::size_t kill_at, std::size_t& rounds) {
    SvbrdfMappingOptions r = o;
    r.checkpoint_dir = checkpoints;
    rounds = 0;
    r.brdf.on_round = [&](int, int of) {
      if (of == 1 && ++rounds == kill_at) throw Killed{};
    };
    return map_svbrdf(s, sample_gamut(), r);
  };
  std::size_t all = 0, resumed = 0, ignored = 0;
  const SvbrdfMappingResult a = run({}, 0, all);
  ASSERT_EQ(a.cluster_heights.size(), 1u);
  ASSERT_GE(all, 9u) << "the test needs more members past the margin than one chunk holds";
  std::printf("%zu of the 28 members tried height rounds\n", all);
  EXPECT_EQ(a.height_refits, all);

  const fs::path dir = fs::temp_directory_path() / ("biscale_height_rounds_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path part = dir / "block-0-0-heights.bin";
  EXPECT_THROW(run(dir, 9, ignored), Killed);  // during the second chunk's first
  ASSERT_TRUE(fs::exists(part));
  EXPECT_FALSE(fs::exists(dir / "block-0-0.bin"));
  const std::string saved = read_text_file(part);
  EXPECT_TRUE(same(a, run(dir, 0, resumed)));
  EXPECT_EQ(resumed, all - 8);  // the first chunk's were saved
  EXPECT_FALSE(fs::exists(part));

  // Its file cut short, with the block to redo, names itself.
  fs::remove(dir / "block-0-0.bin");
  write_text_atomically(part, saved.substr(0, saved.size() - 5));
  try {
    run(dir, 0, ignored);
    ADD_FAILURE() << "a truncated block in progress was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(part.filename().string()), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// A version 1 patches file (no diagonals: every cell split along the rising
// one, the paper's) still reads, and writes back as version 2.
TEST(SvbrdfMapping, AVersionOnePatchesFileReadsWithRisingDiagonals) {
  const PatchesFile v1 = read_patches(fs::path(BISCALE_SAMPLES_DIR) / "../tests/fuzz/seeds/patches/patches.bin");
  ASSERT_EQ(v1.patches.size(), 2u);
  for (const HeightField& f : v1.patches)
    EXPECT_EQ(f.diagonals(), std::vector<Diagonal>(std::size_t(f.n() * f.n()), Diagonal::rising));
  const fs::path path = fs::temp_directory_path() / ("biscale_patches_v2_" + std::to_string(::getpid()) + ".bin");
  write_patches(path, v1);
  const std::string bytes = read_text_file(path);
  EXPECT_NE(bytes.find("\"version\":2"), std::string::npos);
  const PatchesFile v2 = read_patches(path);
  fs::remove(path);
  ASSERT_EQ(v2.patches.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(v2.patches[k].heights(), v1.patches[k].heights());
    EXPECT_EQ(v2.patches[k].diagonals(), v1.patches[k].diagonals());
  }
  EXPECT_EQ(v2.weights, v1.weights);
}

// Two pixels share a tilted frame, one an anisotropic lobe turned about +Z,
// one is tilted the other way; the rest keep the identity frame.
Svbrdf framed_svbrdf() {
  Svbrdf s = small_svbrdf();
  const auto direction = [](double theta_deg, double phi_deg) {
    const double t = theta_deg * kPi / 180.0, p = phi_deg * kPi / 180.0;
    return Eigen::Vector3f(float(std::sin(t) * std::cos(p)), float(std::sin(t) * std::sin(p)), float(std::cos(t)));
  };
  const auto set = [&](int pixel, const Eigen::Vector3f& n, const Eigen::Vector3f& t) {
    s.normals[std::size_t(pixel)] = n;
    s.tangents[std::size_t(pixel)] = (t - t.dot(n) * n).normalized();
  };
  set(1, direction(20, 30), Eigen::Vector3f::UnitX());
  set(2, direction(20, 30), Eigen::Vector3f::UnitX());
  set(6, Eigen::Vector3f::UnitZ(), direction(90, 60));
  set(4, direction(15, 200), Eigen::Vector3f::UnitY());
  return s;
}

TEST(SvbrdfMapping, ShadingFramesMapTheTurnedPixelsAndKeepTheRest) {
  const Svbrdf s = framed_svbrdf();
  const SvbrdfMappingOptions o = small_options();
  const MappingDomains domains(o.brdf);
  const SvbrdfMappingResult unrotated = map_svbrdf(s, sample_gamut(), o);
  const fs::path dir = fs::temp_directory_path() / ("biscale_frames_mapping_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SvbrdfMappingOptions checkpointed = o;
  checkpointed.checkpoint_dir = dir;
  const auto run = [&](int threads, const SvbrdfMappingOptions& options) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    return map_shading_frames(s, sample_gamut(), unrotated, options);
  };
  const SvbrdfMappingResult a = run(2, checkpointed);
  EXPECT_EQ(a.pixels_mapped, 4u);
  // Pixels 1 and 2 share their frame and lobe shape, so one cluster.
  EXPECT_EQ(a.clusters.label[1], a.clusters.label[2]);
  const std::vector<std::uint32_t> turned{1, 2, 4, 6};
  for (std::uint32_t p = 0; p < 8; ++p) {
    const bool framed = std::find(turned.begin(), turned.end(), p) != turned.end();
    EXPECT_EQ(is_framed(s, p), framed) << "pixel " << p;
    const BiscalePatch before = pixel_patch(unrotated, p), after = pixel_patch(a, p);
    const RotatedBrdf target = s.rotated_brdf_at(int(p % 4), int(p / 4));
    const BrdfSamples want = sample_brdf(target, domains.error);
    if (!framed) {
      EXPECT_EQ(after.field.heights(), before.field.heights()) << "pixel " << p;
      EXPECT_EQ(a.pixels[p].weights, unrotated.pixels[p].weights) << "pixel " << p;
      EXPECT_EQ(a.pixels[p].mapped_error, unrotated.pixels[p].mapped_error);
      continue;
    }
    // The tilted pixels' patches rise along their frame's plane; the error
    // reported is the patch's own against the rotated BRDF, and far below
    // that of the unrotated patch left as it was.
    const Ramp ramp = after.field.ramp(),
               plane = frame_ramp(o.brdf.geometry, s.frame_at(int(p % 4), int(p / 4)).normal());
    EXPECT_NEAR(ramp.x_mm, plane.x_mm, 1e-9) << "pixel " << p;
    EXPECT_NEAR(ramp.y_mm, plane.y_mm, 1e-9) << "pixel " << p;
    const double error = patch_error(after, basis(), want, domains.error, o.brdf.error_subdivisions);
    EXPECT_NEAR(a.pixels[p].mapped_error, error, 1e-6) << "pixel " << p;
    const double left = patch_error(before, basis(), want, domains.error, o.brdf.error_subdivisions);
    std::printf(
        "pixel %u: stage 1 %.2f%% in the identity frame; in its own, the unrotated patch %.2f%%, mapped %.2f%%, "
        "printed %.2f%%\n",
        p, 100 * unrotated.pixels[p].mapped_error, 100 * left, 100 * error, 100 * a.pixels[p].printed_error);
    if (p == 6)  // turned about +Z: the rotation carries the anisotropy that stage 1 mapped
      EXPECT_LT(error, unrotated.pixels[p].mapped_error + 0.05);
    else
      EXPECT_LT(error, 0.7 * left) << "pixel " << p;
    EXPECT_GE(a.pixels[p].printed_error, a.pixels[p].mapped_error - 1e-7);  // as above
  }
  // Equal on one thread, after a resume that lost some of the work, and
  // without checkpoints.
  fs::remove(dir / "rep-0.bin");
  fs::remove(dir / "block-1-0.bin");
  EXPECT_TRUE(same(a, run(1, checkpointed)));
  EXPECT_TRUE(same(a, run(1, o)));
  fs::remove_all(dir);

  // Pixel 6's anisotropic lobe is turned by 60 degrees about +Z: its cells
  // take the falling diagonal. The others keep the rising one (the isotropic
  // tilted pixels turn least, whatever their tangent). Without diagonal
  // passes the mapped patches keep those splits; with them (the default) the
  // turned pixels' passes split some cells the other way. The patches file
  // keeps them.
  const auto diagonals_of = [](const SvbrdfMappingResult& r, std::uint32_t p) {
    return pixel_patch(r, p).field.diagonals();
  };
  const std::size_t cells = std::size_t(o.brdf.geometry.n_h * o.brdf.geometry.n_h);
  SvbrdfMappingOptions fixed_splits = o;
  fixed_splits.brdf.frame_diagonal_passes = 0;
  const SvbrdfMappingResult fixed = run(2, fixed_splits);
  std::size_t resplit = 0;
  for (std::uint32_t p = 0; p < 8; ++p) {
    const std::vector<Diagonal> start(cells, p == 6 ? Diagonal::falling : Diagonal::rising);
    EXPECT_EQ(diagonals_of(fixed, p), start) << "pixel " << p;
    const std::vector<Diagonal> mapped = diagonals_of(a, p);
    for (std::size_t c = 0; c < cells; ++c) resplit += mapped[c] != start[c];
    if (std::find(turned.begin(), turned.end(), p) == turned.end()) {
      EXPECT_EQ(mapped, start) << "pixel " << p;
    }
  }
  std::printf("cells of the turned pixels that their diagonal passes split the other way: %zu of %zu\n", resplit,
              turned.size() * cells);
  EXPECT_GT(resplit, 0u);
  const PatchesFile file = patches_from(a, s.width, s.height, o, sample_gamut().data().channels,
                                        int(basis().size()), {});
  const fs::path path = fs::temp_directory_path() / ("biscale_frames_patches_" + std::to_string(::getpid()) + ".bin");
  write_patches(path, file);
  const SvbrdfMappingResult back = mapping_from(read_patches(path), s);
  fs::remove(path);
  for (std::uint32_t p = 0; p < 8; ++p) EXPECT_EQ(diagonals_of(back, p), diagonals_of(a, p)) << "pixel " << p;

  // A normal steeper than the printer's steepest facet names its pixel.
  Svbrdf steep = s;
  steep.normals[5] = Eigen::Vector3f(0.95f, 0.0f, 0.3122499f);
  steep.tangents[5] = Eigen::Vector3f(-0.3122499f, 0.0f, 0.95f);
  try {
    map_shading_frames(steep, sample_gamut(), unrotated, o);
    ADD_FAILURE() << "a normal tilted beyond the limits was mapped";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pixel (1, 1)"), std::string::npos) << e.what();
  }
}

// A turned representative that restarts saves each finished alternation: a
// run killed during its second goes on from there after a resume, with the
// uninterrupted run's result, and a damaged file of its starts names itself.
TEST(SvbrdfMapping, AKilledTurnedRepresentativeResumesAfterItsLastFinishedAlternation) {
  const Svbrdf s = framed_svbrdf();
  SvbrdfMappingOptions o = small_options();
  o.brdf.frame_rounds = 3;
  o.brdf.frame_starts = 3;
  o.brdf.frame_restart_ratio = 1.0;  // a turned start restarts until it reaches its stage-1 error
  // What is checked is that a resume repeats the run, not its accuracy: the
  // weights solves may stop early.
  o.brdf.weights_tolerance = o.refit_tolerance = 1e-6;
  const SvbrdfMappingResult unrotated = map_svbrdf(s, sample_gamut(), o);
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  const SvbrdfMappingResult a = map_shading_frames(s, sample_gamut(), unrotated, o);

  const fs::path dir = fs::temp_directory_path() / ("biscale_frame_starts_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SvbrdfMappingOptions checkpointed = o;
  checkpointed.checkpoint_dir = dir;
  // A turned start reports its rounds out of all its alternations' (the
  // others out of max_rounds): a round past the first alternation's is the
  // second's.
  const int all_rounds = o.brdf.frame_starts * o.brdf.frame_rounds;
  struct Killed {};
  SvbrdfMappingOptions killed = checkpointed;
  killed.brdf.on_round = [&](int round, int rounds) {
    if (rounds == all_rounds && round > o.brdf.frame_rounds) throw Killed{};
  };
  ASSERT_THROW(map_shading_frames(s, sample_gamut(), unrotated, killed), Killed)
      << "no turned representative restarted: this test shows nothing";
  // Of the turned representatives' starts files, one has no representative yet.
  std::vector<fs::path> starts;
  fs::path rep;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string(), suffix = "-starts.bin";
    if (!name.ends_with(suffix)) continue;
    const fs::path its_rep = dir / (name.substr(0, name.size() - suffix.size()) + ".bin");
    if (fs::exists(its_rep)) continue;
    starts.push_back(entry.path());
    rep = its_rep;
  }
  ASSERT_EQ(starts.size(), 1u);

  // The resumed representative's first round is its second alternation's.
  std::vector<int> turned_rounds;
  SvbrdfMappingOptions watched = checkpointed;
  watched.brdf.on_round = [&](int round, int rounds) {
    if (rounds == all_rounds) turned_rounds.push_back(round);
  };
  const std::string damaged = read_text_file(starts[0]);
  EXPECT_TRUE(same(a, map_shading_frames(s, sample_gamut(), unrotated, watched)));
  ASSERT_FALSE(turned_rounds.empty());
  EXPECT_GT(turned_rounds.front(), o.brdf.frame_rounds);

  // Its starts file cut short, with the representative to redo.
  fs::remove(rep);
  write_text_atomically(starts[0], damaged.substr(0, damaged.size() / 2));
  try {
    map_shading_frames(s, sample_gamut(), unrotated, checkpointed);
    ADD_FAILURE() << "a truncated starts file was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(starts[0].filename().string()), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// Two neighbours of one lobe in frames a few degrees apart, each its own
// cluster: the first representative is its stage-1 patch rotated and
// refined, the second starts from the first's refined patch turned into its
// frame.
TEST(SvbrdfMapping, ShadingFrameRepresentativesStartFromTheirNeighbour) {
  Svbrdf s = svbrdf_of(2, {{Rgb(0.20, 0.10, 0.05), 0.15, 0.15}, {Rgb(0.20, 0.10, 0.05), 0.15, 0.15}});
  s.normals[0] = Eigen::Vector3f(0.30f, 0.10f, 1.0f).normalized();
  s.normals[1] = Eigen::Vector3f(0.25f, 0.16f, 1.0f).normalized();
  SvbrdfMappingOptions o = small_options();
  o.shape_tolerance = 1e-4;
  const MappingDomains domains(o.brdf);
  const SvbrdfMappingResult unrotated = map_svbrdf(s, sample_gamut(), o);
  ASSERT_EQ(unrotated.cluster_heights.size(), 1u);
  const SvbrdfMappingResult framed = map_shading_frames(s, sample_gamut(), unrotated, o);
  ASSERT_EQ(framed.cluster_heights.size(), 2u);
  ASSERT_NE(framed.clusters.label[0], framed.clusters.label[1]);
  const RotatedBrdf first = shading_frame_target(s, 0), second = shading_frame_target(s, 1);
  const BiscalePatch start = map_shading_frame(pixel_patch(unrotated, 0), unrotated.pixels[0].mapped_error,
                                               first.frame(), sample_target(first, domains), basis(), o.brdf, domains)
                                 .patch;
  EXPECT_EQ(framed.cluster_heights[framed.clusters.label[0]].heights(), start.field.heights());
  const BrdfMappingResult chained = refine_patch(rotate_patch(start, second.frame(), first.frame()),
                                                 sample_target(second, domains), basis(), o.brdf, domains);
  EXPECT_EQ(framed.cluster_heights[framed.clusters.label[1]].heights(), chained.patch.field.heights());
}

TEST(SvbrdfMapping, RefusesBadOptions) {
  SvbrdfMappingOptions o = small_options();
  o.shape_tolerance = 0.0;
  EXPECT_THROW(o.validate(), Error);
  o = small_options();
  o.refit_tolerance = 0.5;
  EXPECT_THROW(o.validate(), Error);
  o = small_options();
  o.refit_admm_iterations = -1;
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "refit ADMM iterations must be 0 to 100000, not -1",
                      biscale::test::error_of([&] { o.validate(); }));
  o = small_options();
  o.block_pixels = 0;
  EXPECT_THROW(o.validate(), Error);
  o = small_options();
  o.height_margin = -1.0;
  EXPECT_THROW(o.validate(), Error);
  // The options it is made of, each naming its field.
  ClusterOptions c;
  c.member_rounds = 0;
  try {
    c.validate();
    ADD_FAILURE() << "member_rounds 0 passed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("member_rounds"), std::string::npos) << e.what();
  }
  VisibilityOptions v{0};
  EXPECT_THROW(v.validate(), Error);
}

}  // namespace
}  // namespace biscale::mapping
