#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>

#include "../common/mapping_fixtures.hpp"
#include "biscale/capture/virtual_inks.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/measured_brdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/ink_assignment.hpp"
#include "biscale/mapping/shading_frame_mapping.hpp"

namespace biscale::mapping {
namespace {

using namespace test;

// Paper Fig. 9: known bi-scale materials mapped back, unrotated (BRDF
// mapping, Sec. 4.1) and then each in a random shading frame (normal tilted
// up to 30 degrees, any tangent; shading-frame mapping, Sec. 4.2, from the
// unrotated result). The rotated target is the material's own effective BRDF
// at the directions seen from its frame, zero below its horizon.
TEST(BrdfMapping, KnownBiscaleMaterialsAreMappedBack) {
  const BrdfMappingOptions options;
  const MappingDomains domains(options);
  constexpr int kMaterials = 20;
  const auto in_frame = [](const AngularDomain& d, const ShadingFrame& frame) {
    AngularDomain local = d;
    for (DirectionSet* s : {&local.incident, &local.outgoing})
      for (Vec3& w : s->directions) w = frame.to_local(w);
    return local;
  };
  std::vector<BrdfMappingResult> results(kMaterials), framed(kMaterials);
  std::vector<InkAssignment> printed(kMaterials);
  std::vector<double> tilt(kMaterials), turn(kMaterials);
  // Seconds of each material's BRDF mapping and of its shading-frame mapping
  // (the calls share the threads): reported, so that each part's cost is seen.
  std::vector<double> mapping_s(kMaterials), framed_s(kMaterials);
  const auto since = [](std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  tbb::parallel_for(0, kMaterials, [&](int k) {
    const BiscalePatch truth = random_material(100 + std::uint64_t(k));
    const MappingTarget target = target_of(truth, domains);
    auto t0 = std::chrono::steady_clock::now();
    results[std::size_t(k)] = map_brdf(target, basis(), options, domains);
    mapping_s[std::size_t(k)] = since(t0);
    printed[std::size_t(k)] = assign_inks(results[std::size_t(k)].patch, sample_gamut(), target.error, domains.error,
                                          options.error_subdivisions);
    std::mt19937_64 rng(500 + std::uint64_t(k));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    tilt[std::size_t(k)] = 30 * kPi / 180 * u(rng);
    const double azimuth = 2 * kPi * u(rng), spin = 2 * kPi * u(rng), t = tilt[std::size_t(k)];
    const Vec3 normal(std::sin(t) * std::cos(azimuth), std::sin(t) * std::sin(azimuth), std::cos(t));
    const ShadingFrame frame =
        ShadingFrame::from_normal_tangent(normal, rotation_about(normal, spin) * facet_frame(normal).tangent());
    // The turn about the normal from the least-turned frame: what the grid's
    // cells must follow.
    const ShadingFrame least = least_turned_frame(normal);
    turn[std::size_t(k)] = std::atan2(least.bitangent().dot(frame.tangent()), least.tangent().dot(frame.tangent()));
    const MappingTarget rotated{patch_brdf(truth, basis(), in_frame(domains.init, frame), 16),
                                patch_brdf(truth, basis(), in_frame(domains.error, frame), 16)};
    t0 = std::chrono::steady_clock::now();
    framed[std::size_t(k)] = map_shading_frame(results[std::size_t(k)].patch, results[std::size_t(k)].error, frame,
                                               rotated, basis(), options, domains);
    framed_s[std::size_t(k)] = since(t0);
    const HeightField& h = framed[std::size_t(k)].patch.field;
    EXPECT_TRUE(h.is_periodic());
    const Ramp want = frame_ramp(h.geometry(), normal);
    EXPECT_NEAR(h.ramp().x_mm, want.x_mm, 1e-12);
    EXPECT_NEAR(h.ramp().y_mm, want.y_mm, 1e-12);
    EXPECT_LE(h.max_relief() - h.min_relief(), options.limits.max_height_range_mm + 1e-12);
  });
  double mean = 0.0, worst = 0.0, gap = 0.0, worst_gap = -1.0, framed_mean = 0.0, framed_worst = 0.0;
  for (int k = 0; k < kMaterials; ++k) {
    const auto& r = results[std::size_t(k)];
    const auto& p = printed[std::size_t(k)];
    const auto& f = framed[std::size_t(k)];
    std::printf(
        "material %2d: error %.2f%% (fit %.2f%%, start %.2f%%, %d rounds, %s), printed %.2f%%; tilted %4.1f deg, "
        "turned %6.1f deg: %.2f%% (%d rounds, %d start%s); %.1f s + %.1f s\n",
        k, 100 * r.error, 100 * r.fit_error, 100 * r.initial_error, r.rounds, to_string(r.stop).c_str(),
        100 * p.error_after, tilt[std::size_t(k)] * 180 / kPi, turn[std::size_t(k)] * 180 / kPi, 100 * f.error,
        f.rounds, f.starts, f.starts == 1 ? "" : "s", mapping_s[std::size_t(k)], framed_s[std::size_t(k)]);
    mean += r.error / kMaterials;
    worst = std::max(worst, r.error);
    gap += (p.error_after - p.error_before) / kMaterials;
    worst_gap = std::max(worst_gap, p.error_after - p.error_before);
    framed_mean += f.error / kMaterials;
    framed_worst = std::max(framed_worst, f.error);
    EXPECT_LT(r.fit_error, r.initial_error);
    EXPECT_LT(f.fit_error, f.initial_error);
    EXPECT_NEAR(p.error_before, r.error, 1e-9);
  }
  std::printf(
      "known bi-scale materials (%d, 10x40x10x40): mean %.2f%%, max %.2f%% (paper 2.59%%, 4.18%%); printed "
      "minus mapped: mean %+.3f, worst %+.3f points; in local frames: mean %.2f%%, max %.2f%%\n",
      kMaterials, 100 * mean, 100 * worst, 100 * gap, 100 * worst_gap, 100 * framed_mean, 100 * framed_worst);
  double mapping_total = 0.0, framed_total = 0.0;
  for (int k = 0; k < kMaterials; ++k) {
    mapping_total += mapping_s[std::size_t(k)];
    framed_total += framed_s[std::size_t(k)];
  }
  std::printf(
      "seconds of the calls, summed over the materials: BRDF mapping %.1f (at most %.1f a material), "
      "shading frames %.1f\n",
      mapping_total, *std::max_element(mapping_s.begin(), mapping_s.end()), framed_total);
  // The issues' targets.
  EXPECT_LE(mean, 0.03);
  EXPECT_LE(worst, 0.05);
  // Issue 14 asks for printed within 0.5 points of mapped, on the mean over the set.
  EXPECT_LE(gap, 0.005);
  // Issue 15 asks for mean <= 3% and max <= 5% in local frames. A turn
  // between quarter turns leaves no grid counterpart of the truth (the
  // paper's Sec. 7), so the turned start lies far from its optimum and its
  // rounds wander among local minima; the restarts with the next seeds
  // (frame_starts) are what keep the worst frame out of a poor one.
  EXPECT_LE(framed_mean, 0.03);
  EXPECT_LE(framed_worst, 0.05);
}

TEST(BrdfMapping, InitializationFindsAPyramidsSlopes) {
  BrdfMappingOptions options;
  const MappingDomains domains(options);
  // Planar quads, slopes 40 and 20 degrees; one printable ink on every facet.
  const int n = 5;
  const double t0 = std::tan(40 * kPi / 180), t1 = std::tan(20 * kPi / 180), p = 0.14;
  const std::vector<double> rise = {0.0, p * t0, p * (t0 + t1), p * (t0 + t1), p * t0};
  std::vector<double> free;
  for (int b = 0; b < n; ++b)
    for (int a = 0; a < n; ++a) free.push_back(rise[std::size_t(a)] + rise[std::size_t(b)]);
  BiscalePatch truth{periodic(free, n, p), {}};
  truth.weights = printable(1234).replicate(truth.field.facet_count(), 1);
  const BiscalePatch init = initial_patch(target_of(truth, domains), basis(), options, domains);
  const double s0 = std::atan((init.field.height(1, 0) - init.field.height(0, 0)) / p) * 180 / kPi;
  const double s1 = std::atan((init.field.height(2, 0) - init.field.height(1, 0)) / p) * 180 / kPi;
  std::printf("pyramid slopes 40, 20 degrees: initialization %.1f, %.1f\n", s0, s1);
  EXPECT_NEAR(s0, 40.0, 6.0);
  EXPECT_NEAR(s1, 20.0, 6.0);
  // Symmetric and planar quads: the other half falls as the first rises.
  EXPECT_NEAR(init.field.height(4, 0) - init.field.height(5, 0), init.field.height(1, 0) - init.field.height(0, 0),
              1e-12);
  EXPECT_NEAR(init.field.height(1, 1) - init.field.height(1, 0), init.field.height(0, 1) - init.field.height(0, 0),
              1e-12);
}

// With and without diagonal passes, which must not split a cell into
// facets steeper than the limit.
TEST(BrdfMapping, RespectsManufacturingLimits) {
  BrdfMappingOptions options = quick_options();
  options.limits = {0.02, 10 * kPi / 180};
  const MappingDomains domains(options);
  for (int passes : {0, 2}) {
    options.diagonal_passes = passes;
    const BrdfMappingResult r = map_brdf(target_of(random_material(7), domains), basis(), options, domains);
    const HeightField& h = r.patch.field;
    EXPECT_LE(h.max_height() - h.min_height(), 0.02 + 1e-12);
    for (int f = 0; f < h.facet_count(); ++f) {
      const Vec3 nf = h.facet_normal(f);
      EXPECT_LE(std::hypot(nf.x(), nf.y()) / nf.z(), std::tan(10 * kPi / 180) + 1e-9) << "facet " << f;
    }
    for (int f = 0; f < h.facet_count(); ++f) {
      EXPECT_GE(r.patch.weights.row(f).minCoeff(), 0.0);
      EXPECT_LE(r.patch.weights.row(f).sum(), 1.0 + 1e-9);
    }
  }
}

// A known material whose cells are split both ways, started from its own
// heights and weights with every cell rising: diagonal passes split the
// cells as the material does (but for some of the least bent, on a grid fine
// enough to tell them apart).
TEST(BrdfMapping, ADiagonalPassSplitsEachCellAsTheMaterialDoes) {
  BrdfMappingOptions o = quick_options();
  o.max_rounds = 4;
  o.patience = 1;
  o.min_reduction = 0.0;  // a round or pass stalls only where it gains nothing
  o.error_grid = {6, 16};
  o.step_phi = 8;
  o.fit_subdivisions = 10;
  const MappingDomains domains(o);
  BiscalePatch truth = random_material(21);
  std::vector<Diagonal> diagonals;
  std::mt19937_64 rng(3);
  for (int c = 0; c < truth.field.n() * truth.field.n(); ++c)
    diagonals.push_back(rng() % 2 ? Diagonal::falling : Diagonal::rising);
  truth.field = HeightField(truth.field.geometry(), truth.field.heights(), diagonals);
  const MappingTarget target = target_of(truth, domains);
  const BiscalePatch start{HeightField(truth.field.geometry(), truth.field.heights()), truth.weights};
  // The share of the cells split as the material's, each counted by how far
  // its two splits differ: a nearly planar cell may go either way.
  const auto matching = [&](const HeightField& f) {
    double matched = 0.0, all = 0.0;
    for (int j = 0; j < f.n(); ++j)
      for (int i = 0; i < f.n(); ++i) {
        const double bend =
            std::abs(f.height(i, j) + f.height(i + 1, j + 1) - f.height(i + 1, j) - f.height(i, j + 1));
        const std::size_t c = std::size_t(j * f.n() + i);
        all += bend;
        if (f.diagonals()[c] == diagonals[c]) matched += bend;
      }
    return matched / all;
  };
  const BrdfMappingResult fixed = refine_patch(start, target, basis(), o, domains);
  o.diagonal_passes = 3;
  const BrdfMappingResult passed = refine_patch(start, target, basis(), o, domains);
  std::printf("cells split as the material's, by their bend: %.0f%% without a pass, %.0f%% with three; error "
              "%.2f%% -> %.2f%%\n",
              100 * matching(fixed.patch.field), 100 * matching(passed.patch.field), 100 * fixed.error,
              100 * passed.error);
  EXPECT_EQ(fixed.patch.field.diagonals(), start.field.diagonals());
  EXPECT_GE(matching(passed.patch.field), 0.9);
  EXPECT_LT(passed.error, 0.5 * fixed.error);
}

TEST(BrdfMapping, SameResultWithAnyThreadCount) {
  const BrdfMappingOptions options = quick_options();
  const MappingDomains domains(options);
  const MappingTarget target = target_of(random_material(9), domains);
  const auto run = [&](int threads) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    return map_brdf(target, basis(), options, domains);
  };
  const auto t0 = std::chrono::steady_clock::now();
  const BrdfMappingResult a = run(1);
  const auto t1 = std::chrono::steady_clock::now();
  const BrdfMappingResult b = run(2);
  const auto t2 = std::chrono::steady_clock::now();
  std::printf("1 thread %.1fs, 2 threads %.1fs, rounds %d\n", std::chrono::duration<double>(t1 - t0).count(),
              std::chrono::duration<double>(t2 - t1).count(), a.rounds);
  EXPECT_EQ(a.patch.field.heights(), b.patch.field.heights());
  EXPECT_EQ(a.patch.weights, b.patch.weights);
  EXPECT_EQ(a.error, b.error);
  // The seed draws the rounds' step directions.
  BrdfMappingOptions reseeded = options;
  reseeded.seed = 2;
  EXPECT_NE(map_brdf(target, basis(), reseeded, domains).patch.field.heights(), a.patch.field.heights());
}

// Every round stalls when none may lower the error by 99%: the alternation
// then stops after exactly `patience` rounds.
TEST(BrdfMapping, StopsAfterPatienceStalledRounds) {
  BrdfMappingOptions o = quick_options();
  o.max_rounds = 6;
  o.min_reduction = 0.99;
  const MappingDomains domains(o);
  const MappingTarget target = target_of(random_material(4), domains);
  const BiscalePatch start = initial_patch(target, basis(), o, domains);
  for (int patience : {1, 2, 3}) {
    o.patience = patience;
    const BrdfMappingResult r = refine_patch(start, target, basis(), o, domains);
    EXPECT_EQ(r.rounds, patience);
    EXPECT_NE(r.stop, MappingStop::max_rounds);
  }
}

TEST(BrdfMapping, RefusesBadOptionsAndStarts) {
  BrdfMappingOptions o;
  o.limits.max_slope_rad = 2.0;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.min_reduction = 1.5;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.step_phi = 41;  // more than the 10 x 40 error grid's phi columns
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.patience = 0;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.frame_patience = 0;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.frame_rounds = 0;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.frame_diagonal_passes = -1;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.frame_starts = 0;
  EXPECT_THROW(o.validate(), Error);
  for (double ratio : {0.99, -1.0, std::nan("")}) {
    o = {};
    o.frame_restart_ratio = ratio;
    EXPECT_THROW(o.validate(), Error) << ratio;
  }
  for (double tolerance : {0.0, -1e-9, 0.01, std::nan("")}) {
    o = {};
    o.weights_tolerance = tolerance;
    EXPECT_PRED_FORMAT2(::testing::IsSubstring, "weights tolerance", [&] {
      try {
        o.validate();
      } catch (const Error& e) {
        return std::string(e.what());
      }
      return std::string("accepted");
    }());
  }
  o = quick_options();
  const MappingDomains domains(o);
  BiscalePatch wrong{HeightField::flat({3, 0.14}), Eigen::MatrixXd::Zero(18, Eigen::Index(basis().size()))};
  const MappingTarget target = target_of(random_material(3), domains);
  EXPECT_THROW(refine_patch(wrong, target, basis(), o, domains), Error);
  // Domains built for other options.
  BrdfMappingOptions other = o;
  other.error_grid = {2, 8};
  EXPECT_THROW(refine_patch(initial_patch(target, basis(), o, domains), target, basis(), other, domains), Error);
}

// A user's first try: the virtual ink set's own BRDF for one ink. Every
// facet's weights must stay printable: the nearest-ink quantization alone
// left facets with all-zero weights, which quantize to the darkest ink.
TEST(BrdfMapping, AnInksOwnBrdfIsPrintedAsWellAsMapped) {
  const BrdfMappingOptions options;
  const MappingDomains domains(options);
  const capture::VirtualInkSet inks = capture::VirtualInkSet::read(BISCALE_SAMPLES_DIR "/inks/virtual_inks.json");
  const capture::VirtualInkBrdf brdf = inks.brdf({200, 120, 30, 220});
  const MappingTarget target = sample_target(brdf, domains);
  const BrdfMappingResult r = map_brdf(target, basis(), options, domains);
  const InkAssignment a = assign_inks(r.patch, sample_gamut(), target.error, domains.error, options.error_subdivisions);
  const BiscalePatch flat{HeightField::flat(options.geometry),
                          sample_gamut()
                              .weights_of({200, 120, 30, 220})
                              .weights.transpose()
                              .replicate(options.geometry.n_h * options.geometry.n_h * 2, 1)};
  const double flat_error = patch_error(flat, basis(), target.error, domains.error, options.error_subdivisions);
  std::printf("ink 200,120,30,220: mapped %.2f%%, printed %.2f%%; a flat patch of the ink %.2f%%\n",
              100 * a.error_before, 100 * a.error_after, 100 * flat_error);
  EXPECT_LE(a.error_after, 0.05);
}

TEST(BrdfMapping, BundledMeasuredBrdfs) {
  const BrdfMappingOptions options;
  const MappingDomains domains(options);
  for (const char* name : {"satin_purple_rgb", "paper_blue_rgb"}) {
    const Brdf brdf = load_brdf(std::string(BISCALE_SAMPLES_DIR) + "/rgl/" + name + ".bsdf");
    const MappingTarget target = sample_target(brdf, domains);
    const BrdfMappingResult r = map_brdf(target, basis(), options, domains);
    const InkAssignment inks =
        assign_inks(r.patch, sample_gamut(), target.error, domains.error, options.error_subdivisions);
    std::printf("RGL %s: mapped %.2f%%, printed %.2f%% (start %.2f%%, %d rounds)\n", name, 100 * inks.error_before,
                100 * inks.error_after, 100 * r.initial_error, r.rounds);
    EXPECT_TRUE(std::isfinite(inks.error_after));
    EXPECT_LE(r.fit_error, r.initial_error);
  }
}

TEST(BrdfMapping, OneBrdfKeepsEveryFacetsWeightsEqual) {
  BrdfMappingOptions o = quick_options();
  o.one_brdf = true;
  const MappingDomains d(o);
  const BrdfMappingResult r = map_brdf(
      sample_target(Brdf(CookTorrance{Rgb::Constant(0.05), Rgb::Constant(0.4), 0.6, 0.661}), d), basis(), o, d);
  for (Eigen::Index f = 1; f < r.patch.weights.rows(); ++f)
    EXPECT_EQ((r.patch.weights.row(f) - r.patch.weights.row(0)).norm(), 0.0) << "facet " << f;
  EXPECT_GT(r.patch.field.max_height() - r.patch.field.min_height(), 0.0);  // heights alone shape the lobe
  EXPECT_LE(r.fit_error, r.initial_error);
}

}  // namespace
}  // namespace biscale::mapping
