#include <gtest/gtest.h>
#include <tbb/parallel_for.h>
#include <zlib.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <numeric>
#include <random>

#include "../common/test_util.hpp"
#include "biscale/capture/virtual_inks.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/reconstruct/reconstruct.hpp"

namespace fs = std::filesystem;

namespace biscale::gamut {
namespace {

// The virtual ink set's ground truth on a grid of `levels` per channel (the
// chart's 8 by default), as a lab would measure it.
GamutInput virtual_ink_input(const GamutOptions& o, int levels) {
  const capture::VirtualInkSet inks = capture::VirtualInkSet::read(test::samples_dir() / "inks" / "virtual_inks.json");
  GamutInput in;
  in.channels = {"R", "G", "B", "W"};
  const int n = levels * levels * levels * levels;
  for (int k = 0; k < n; ++k) {
    InkValues ink(4);
    for (int c = 0, rest = k; c < 4; ++c, rest /= levels)
      ink[std::size_t(3 - c)] = std::uint8_t(std::lround(255.0 * (rest % levels) / (levels - 1)));
    in.inks.push_back(ink);
  }
  const AngularDomain domain = basis_fit_domain(o.basis);
  in.samples.resize(in.inks.size());
  tbb::parallel_for(std::size_t(0), in.inks.size(),
                    [&](std::size_t k) { in.samples[k] = sample_brdf(inks.brdf(in.inks[k]), domain); });
  in.provenance = {{"source", "virtual ink set ground truth"}};
  return in;
}

// The gamut file's checksum of an edited content (docs/formats.md).
std::string crc32_hex(const std::string& text) {
  const uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(text.data()), uInt(text.size()));
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08lx", static_cast<unsigned long>(crc));
  return buf;
}

BrdfSamples combine(const std::vector<BrdfSamples>& s, const InterpolatedWeights& r) {
  BrdfSamples out = BrdfSamples::Zero(s[0].rows(), 3);
  for (std::size_t k = 0; k < r.neighbours.size(); ++k) out += r.coefficients[k] * s[std::size_t(r.neighbours[k])];
  return out;
}

// One build of the full 4096-combination gamut, checked several ways.
TEST(Gamut, VirtualInkSetBasisInterpolationAndLookup) {
  GamutOptions o;
  const GamutInput in = virtual_ink_input(o, 8);
  const auto t0 = std::chrono::steady_clock::now();
  const Gamut g = build_gamut(in, o);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const GamutData& d = g.data();
  const BasisFitSummary& s = d.fit;
  std::printf(
      "virtual inks, %zu-term basis: %d combinations, fit error mean %.2f%%, 95th %.2f%%, max %.2f%% (best "
      "unconstrained %zu-term ACLS: rms %.2f%%; %s, %d rounds; build %.1f s)\n",
      d.basis.size(), s.combinations, 100 * s.mean_error, 100 * s.p95_error, 100 * s.max_error, d.basis.size(),
      100 * s.acls_error, s.termination.c_str(), s.refine_rounds, seconds);
  // What this ink set allows 6 terms: no non-negative 6-term basis, Cook-Torrance
  // or tabulated, does much better than ACLS's tabulated one, and the
  // Cook-Torrance fit must come close to it. (Issue 7 asks for a mean of 3%:
  // these inks' continuous roughness under three independent RGB tints need
  // about 12 terms for that.)
  EXPECT_LE(s.mean_error, 1.2 * s.acls_error);
  EXPECT_LE(s.mean_error, 0.08);

  // The interpolation, in both ink spaces: leave-one-out over the 8-level
  // grid (each combination predicted from its 5 nearest others), and between
  // the chart's levels, at random inks no tile holds, against the virtual
  // ink set's ground truth there. Each predicted as the paper interpolates
  // BRDFs (sum w_k rho_k) and through the basis weights (what the lookup
  // table stores).
  const AngularDomain domain = basis_fit_domain(o.basis);
  const capture::VirtualInkSet inks = capture::VirtualInkSet::read(test::samples_dir() / "inks" / "virtual_inks.json");
  std::vector<InkValues> off_grid(256, InkValues(4));
  std::mt19937_64 ink_rng(21);
  for (InkValues& ink : off_grid)
    for (std::uint8_t& v : ink) v = std::uint8_t(ink_rng() % 256);
  std::vector<BrdfSamples> off_grid_truth(off_grid.size());
  tbb::parallel_for(std::size_t(0), off_grid.size(),
                    [&](std::size_t q) { off_grid_truth[q] = sample_brdf(inks.brdf(off_grid[q]), domain); });
  const auto coordinates = [](const InkValues& ink) {
    Eigen::VectorXd c(4);
    for (int k = 0; k < 4; ++k) c[k] = ink[std::size_t(k)] / 255.0;
    return c;
  };
  Eigen::MatrixXd measured(Eigen::Index(d.measured_inks.size()), 4);
  for (std::size_t c = 0; c < d.measured_inks.size(); ++c)
    measured.row(Eigen::Index(c)) = coordinates(d.measured_inks[c]).transpose();
  struct Errors {
    std::vector<double> loo, loo_basis, between, between_basis;
  };
  const auto errors_in = [&](const InkInterpolation& interpolation) {
    Errors e{std::vector<double>(in.inks.size()), std::vector<double>(in.inks.size()),
             std::vector<double>(off_grid.size()), std::vector<double>(off_grid.size())};
    tbb::parallel_for(std::size_t(0), in.inks.size(), [&](std::size_t c) {
      const InterpolatedWeights r = interpolation.interpolate(coordinates(in.inks[c]), int(c));
      EXPECT_EQ(r.neighbours.size(), 5u);
      e.loo[c] = relative_brdf_error(in.samples[c], combine(in.samples, r), domain);
      e.loo_basis[c] = relative_brdf_error(in.samples[c], g.mixture(r.weights, domain), domain);
    });
    tbb::parallel_for(std::size_t(0), off_grid.size(), [&](std::size_t q) {
      const InterpolatedWeights r = interpolation.interpolate(coordinates(off_grid[q]));
      e.between[q] = relative_brdf_error(off_grid_truth[q], combine(in.samples, r), domain);
      e.between_basis[q] = relative_brdf_error(off_grid_truth[q], g.mixture(r.weights, domain), domain);
    });
    return e;
  };
  const auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
  };
  const auto max = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  ASSERT_EQ(g.interpolation().options().space, InkSpace::tone);  // the default
  InterpolationOptions paper = o.interpolation;
  paper.space = InkSpace::coverage;
  const Errors tone = errors_in(g.interpolation());
  const Errors coverage = errors_in(InkInterpolation(measured, d.measured_weights, g.gram(), paper));
  std::printf(
      "K=5 interpolation  leave-one-out mean / max (through the basis)  between levels mean / max (through "
      "the basis)\n");
  const auto row = [&](const char* name, const Errors& e) {
    std::printf("  %-8s         %5.2f%% / %5.2f%% (%5.2f%%)                   %5.2f%% / %5.2f%% (%5.2f%%)\n", name,
                100 * mean(e.loo), 100 * max(e.loo), 100 * mean(e.loo_basis), 100 * mean(e.between),
                100 * max(e.between), 100 * mean(e.between_basis));
  };
  row("coverage", coverage);
  row("tone", tone);
  for (std::size_t c = 0; c < 4; ++c) {
    std::printf("  tone curve %s:", d.channels[c].c_str());
    const ToneCurve& t = g.interpolation().tone_curves()[c];
    for (std::size_t k = 0; k < t.coverage().size(); ++k) std::printf(" %.3f", t.linearised()[k]);
    std::printf("\n");
  }
  // Issue 17 asks for a leave-one-out mean of 3% at K = 5.
  EXPECT_LE(mean(tone.loo), 0.03);
  EXPECT_LT(mean(tone.loo), mean(coverage.loo));
  EXPECT_LT(mean(tone.between), mean(coverage.between));

  // Every printable combination's own weights look up to it.
  std::size_t hits = 0;
  for (std::size_t e = 0; e < g.lookup().size(); e += 7) {
    const InkMatch m = g.lookup().query(g.lookup_weights().row(Eigen::Index(e)).transpose());
    EXPECT_LE(m.error, 1e-12);
    hits += m.ink == g.lookup_inks()[e];
  }
  for (std::size_t c = 0; c < d.measured_inks.size(); c += 13) {
    const InkMatch m = g.lookup().query(d.measured_weights.row(Eigen::Index(c)).transpose());
    EXPECT_EQ(m.ink, d.measured_inks[c]);
    EXPECT_EQ(m.error, 0.0);
  }
  EXPECT_EQ(hits, (g.lookup().size() + 6) / 7);
  EXPECT_EQ(g.lookup().size(), 65536u + 4096u - 16u);  // the 8- and 16-level grids share their 2^4 corners
  // Every entry's weights are valid (mapping bounds one-ink patches by it).
  EXPECT_GE(g.lookup_weights().minCoeff(), 0.0);
  EXPECT_LE(g.lookup_weights().rowwise().sum().maxCoeff(), 1.0 + 1e-12);
  // Any request, printable or not, goes to the nearest entry in the metric:
  // checked against a brute-force search.
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.0, 0.5);
  for (int q = 0; q < 20; ++q) {
    Eigen::VectorXd w(Eigen::Index(d.basis.size()));
    for (Eigen::Index m = 0; m < w.size(); ++m) w[m] = u(rng);
    const InkMatch m = g.lookup().query(w);
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index e = 0; e < g.lookup_weights().rows(); ++e) {
      const Eigen::VectorXd diff = g.lookup_weights().row(e).transpose() - w;
      best = std::min(best, diff.dot(g.gram() * diff));
    }
    EXPECT_NEAR(m.error, std::sqrt(best / w.dot(g.gram() * w)), 1e-9);
    const BrdfSamples want = g.mixture(w, domain), got = g.mixture(m.weights, domain);
    EXPECT_NEAR(m.error, relative_brdf_error(want, got, domain), 1e-9);  // the core metric, exactly
  }

  // The file: round trip.
  test::TempDir dir;
  write_gamut(dir / "inks.gamut", g, false);
  const Gamut back = read_gamut(dir / "inks.gamut");
  EXPECT_EQ(back.data().measured_inks, d.measured_inks);
  EXPECT_LT((back.data().measured_weights - d.measured_weights).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(back.lookup().size(), g.lookup().size());
  EXPECT_LT((back.lookup_weights() - g.lookup_weights()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(back.data().basis[2].alpha, d.basis[2].alpha);
}

// Issue 17's basis size from the data, on the virtual ink set's 8-level
// chart: the chosen size must fit it at a mean of 3% and a worst of 12%.
TEST(Gamut, VirtualInkSetBasisSizeFromTheData) {
  GamutOptions o;
  o.basis.size_rule = BasisSizeRule{};
  const GamutInput in = virtual_ink_input(o, 8);
  const auto t0 = std::chrono::steady_clock::now();
  const BasisFit fit = fit_brdf_basis(in.samples, o.basis);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const BasisFitSummary& s = fit.summary;
  std::printf("virtual inks, basis size from the data (%.1f s):\n  N_m   mean    95th     max  rounds\n", seconds);
  for (const BasisSizePoint& p : s.size_curve)
    std::printf("  %3d %6.2f%% %6.2f%% %6.2f%% %6d\n", p.terms, 100 * p.mean_error, 100 * p.p95_error,
                100 * p.max_error, p.refine_rounds);
  std::printf("  choice: %s\n", s.size_choice.c_str());
  EXPECT_LE(s.mean_error, 0.03);
  EXPECT_LE(s.max_error, 0.12);
  for (std::size_t k = 1; k < s.size_curve.size(); ++k)
    EXPECT_LE(s.size_curve[k].rms_error, s.size_curve[k - 1].rms_error * (1 + 1e-9));
}

// The curve of a size chosen from the data is in the file, and a file whose
// choice is not on its curve is refused.
TEST(Gamut, ABasisSizeCurveIsWrittenAndReadBack) {
  GamutOptions o;
  o.basis.restarts = 1;
  o.basis.size_rule = BasisSizeRule{.min_terms = 2, .max_terms = 4, .enough = 0.0};
  o.lut_levels = 4;
  const Gamut g = build_gamut(virtual_ink_input(o, 3), o);
  const BasisFitSummary& s = g.data().fit;
  ASSERT_EQ(s.size_curve.size(), 3u);  // a threshold of 0 is never reached: every size is fitted
  EXPECT_EQ(g.data().options.basis.terms, int(g.data().basis.size()));
  test::TempDir dir;
  write_gamut(dir / "inks.gamut", g, false);
  const Gamut back = read_gamut(dir / "inks.gamut");
  const BasisFitSummary& r = back.data().fit;
  ASSERT_EQ(r.size_curve.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(r.size_curve[k].terms, s.size_curve[k].terms);
    EXPECT_EQ(r.size_curve[k].mean_error, s.size_curve[k].mean_error);
    EXPECT_EQ(r.size_curve[k].rms_error, s.size_curve[k].rms_error);
  }
  EXPECT_EQ(r.size_choice, s.size_choice);
  ASSERT_TRUE(back.data().options.basis.size_rule);
  EXPECT_EQ(back.data().options.basis.size_rule->max_terms, 4);

  nlohmann::json file = nlohmann::json::parse(std::ifstream(dir / "inks.gamut"));
  nlohmann::json& curve = file["content"]["basis_fit"]["summary"]["size_curve"];
  for (nlohmann::json& p : curve) p["terms"] = p["terms"].get<int>() + 5;
  file["checksum"] = "crc32:" + crc32_hex(file["content"].dump());
  std::ofstream(dir / "moved.gamut") << file.dump();
  EXPECT_NE(test::error_of([&] { read_gamut(dir / "moved.gamut"); }).find("is not among the fitted sizes"),
            std::string::npos);
  // A version 2 reader knew no size rule: such a file is read with its N_m given.
  file = nlohmann::json::parse(std::ifstream(dir / "inks.gamut"));
  file["version"] = 2;
  std::ofstream(dir / "v2.gamut") << file.dump();
  const Gamut v2 = read_gamut(dir / "v2.gamut");
  EXPECT_FALSE(v2.data().options.basis.size_rule);
  EXPECT_TRUE(v2.data().fit.size_curve.empty());
  EXPECT_EQ(v2.data().basis.size(), g.data().basis.size());
}

TEST(Gamut, AFitWithoutAclsStartsIsWrittenAndReadBack) {
  // No ACLS start leaves no bound to record (null in the file), not a file
  // that no reader takes.
  GamutOptions o;
  o.basis.restarts = 0;
  o.lut_levels = 4;
  const Gamut g = build_gamut(virtual_ink_input(o, 3), o);
  EXPECT_TRUE(std::isinf(g.data().fit.acls_error));
  test::TempDir dir;
  write_gamut(dir / "inks.gamut", g, false);
  const Gamut back = read_gamut(dir / "inks.gamut");
  EXPECT_TRUE(std::isinf(back.data().fit.acls_error));
  EXPECT_EQ(back.data().basis[0].alpha, g.data().basis[0].alpha);
  EXPECT_EQ(back.data().options.basis.restarts, 0);
  EXPECT_EQ(back.data().options.interpolation.space, InkSpace::tone);
  EXPECT_EQ(back.interpolation().tone_curves()[1].linearised(), g.interpolation().tone_curves()[1].linearised());
}

TEST(Gamut, AVersion1FileInterpolatesInCoverageAsItWasBuilt) {
  // The bundled gamut predates tone curves (format version 1, no
  // interpolation.space): it is read, and queried the way it was built.
  const Gamut g = read_gamut(test::samples_dir() / "gamut" / "virtual_inks.gamut");
  EXPECT_EQ(g.data().options.interpolation.space, InkSpace::coverage);
  for (const ToneCurve& t : g.interpolation().tone_curves()) EXPECT_EQ(t.linearised(), (std::vector<double>{0.0, 1.0}));
  // A version 2 file must say which space it uses.
  nlohmann::json file = nlohmann::json::parse(std::ifstream(test::samples_dir() / "gamut" / "virtual_inks.gamut"));
  file["version"] = 2;
  test::TempDir dir;
  json_util::write_file(dir / "v2.gamut", file);
  EXPECT_NE(test::error_of([&] { read_gamut(dir / "v2.gamut"); }).find("content.interpolation: missing field 'space'"),
            std::string::npos)
      << test::error_of([&] { read_gamut(dir / "v2.gamut"); });
}

TEST(Gamut, OptionsAreValidatedByField) {
  EXPECT_NO_THROW(GamutOptions{}.validate());
  GamutOptions o;
  o.lut_levels = 1;
  EXPECT_EQ(test::error_of([&] { o.validate(); }), "gamut options: lut_levels must be 2 to 256, not 1");
  o = {};
  o.interpolation.regularization = 0.0;
  EXPECT_NE(test::error_of([&] { o.validate(); }).find("regularization"), std::string::npos);
  o = {};
  o.basis.terms = 0;
  EXPECT_NE(test::error_of([&] { build_gamut({}, o); }).find("terms"), std::string::npos);
}

TEST(Gamut, RefusesDamagedFilesAndBadInput) {
  GamutOptions o;
  o.basis.restarts = 1;
  o.lut_levels = 4;
  const GamutInput in = virtual_ink_input(o, 3);
  const Gamut g = build_gamut(in, o);
  test::TempDir dir;
  const fs::path file = dir / "inks.gamut";
  write_gamut(file, g, false);
  EXPECT_NE(test::error_of([&] { write_gamut(file, g, false); }).find("already exists"), std::string::npos);
  std::ifstream f(file);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto write = [&](const std::string& name, const std::string& t) {
    std::ofstream(dir / name) << t;
    return dir / name;
  };
  // Truncated.
  EXPECT_NE(test::error_of([&] {
              read_gamut(write("cut.gamut", text.substr(0, text.size() / 2)));
            }).find("truncated or damaged"),
            std::string::npos);
  // One weight changed: the checksum no longer matches.
  nlohmann::json j = nlohmann::json::parse(text);
  j["content"]["measured"][3]["weights"][0] = 0.123;
  EXPECT_NE(test::error_of([&] { read_gamut(write("edited.gamut", j.dump())); }).find("corrupted"), std::string::npos);
  // A newer version, and something else entirely.
  j = nlohmann::json::parse(text);
  j["version"] = 4;
  EXPECT_NE(test::error_of([&] { read_gamut(write("new.gamut", j.dump())); }).find("newer"), std::string::npos);
  j["format"] = "biscale-rig";
  EXPECT_NE(test::error_of([&] { read_gamut(write("rig.gamut", j.dump())); }).find("biscale-gamut"), std::string::npos);
  EXPECT_NE(test::error_of([&] { read_gamut(dir / "none.gamut"); }).find("cannot open"), std::string::npos);

  // Bad input to the build.
  GamutInput few = in;
  few.inks.resize(3);
  few.samples.resize(3);
  EXPECT_NE(test::error_of([&] { build_gamut(few, o); }).find("needs at least 5"), std::string::npos);
  GamutInput black = in;
  black.samples[4].setZero();
  EXPECT_NE(test::error_of([&] { build_gamut(black, o); }).find("combination 4 is black"), std::string::npos);
  GamutInput twice = in;
  twice.channels[2] = twice.channels[0];
  EXPECT_NE(test::error_of([&] { build_gamut(twice, o); }).find("ink channel '" + in.channels[0] + "' is named twice"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { g.weights_of({1, 2}); }).find("the gamut has 4 channels"), std::string::npos);
  EXPECT_NE(test::error_of([&] { g.lookup().query(Eigen::VectorXd::Zero(2)); }).find("the basis has 6 terms"),
            std::string::npos);
}

TEST(Gamut, ReadsWhatReconstructWrites) {
  // The measurements format's writer (reconstruct) and reader (gamut) agree:
  // every combination tile comes back with its ink values and BRDF; flagged
  // and control tiles are counted, not used.
  charts::InkChartOptions chart_options;
  chart_options.inks = charts::InkSet::parse("C,M,Y", 3);
  chart_options.controls = {{"base", {0, 0, 0}, 2}};
  chart_options.fiducials = false;
  const charts::InkChart chart = charts::layout_ink_chart(chart_options);
  reconstruct::Measurements m;
  m.provenance = {{"chart", "/lab/chart.json"}};
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.05, 0.6);
  for (std::size_t t = 0; t < chart.tiles.size(); ++t) {
    reconstruct::TileMeasurement tm;
    tm.tile = int(t);
    tm.fit.brdf = CookTorrance{Rgb(u(rng), u(rng), u(rng)), Rgb(u(rng), u(rng), u(rng)), u(rng), 0.661};
    tm.fit.converged = true;
    if (t == 4) tm.fit.flags = {"saturated"};
    m.tiles.push_back(tm);
  }
  test::TempDir dir;
  reconstruct::write_measurements(dir / "m", m, chart, false);
  const GamutOptions options;
  const GamutInput in = read_measurements(dir / "m", options);
  EXPECT_EQ(in.channels, chart_options.inks.channels);
  EXPECT_EQ(in.provenance["skipped_flagged"], 1);
  EXPECT_EQ(in.provenance["skipped_controls"], 2);
  EXPECT_EQ(in.provenance["chart"], "/lab/chart.json");
  ASSERT_EQ(in.inks.size(), 27u - 1u);
  const AngularDomain domain = basis_fit_domain(options.basis);
  std::size_t k = 0;
  for (std::size_t t = 0; t < chart.tiles.size(); ++t) {
    const charts::ChartTile& tile = chart.tiles[t];
    if (tile.kind != "combination" || t == 4) continue;
    InkValues want;
    for (int level : tile.levels) want.push_back(chart_options.inks.level_value(level));
    EXPECT_EQ(in.inks[k], want) << "tile " << t;
    ASSERT_TRUE(in.brdfs[k].has_value());
    EXPECT_EQ(in.brdfs[k]->alpha, m.tiles[t].fit.brdf.alpha);
    EXPECT_TRUE((in.brdfs[k]->kd == m.tiles[t].fit.brdf.kd).all());
    EXPECT_LT(relative_brdf_error(sample_brdf(Brdf(m.tiles[t].fit.brdf), domain), in.samples[k], domain), 1e-12);
    ++k;
  }
  EXPECT_EQ(k, in.inks.size());
}

TEST(Gamut, ReadsTheMeasurementsFileOfReconstruct) {
  test::TempDir dir;
  nlohmann::json tiles = nlohmann::json::array();
  const capture::VirtualInkSet inks = capture::VirtualInkSet::read(test::samples_dir() / "inks" / "virtual_inks.json");
  int index = 0;
  for (int r : {0, 255})
    for (int gr : {0, 255})
      for (int b : {0, 255})
        for (int w : {0, 128, 255}) {
          const CookTorrance ct{Rgb(0.05 + r / 2550.0, 0.06, 0.04 + w / 600.0), Rgb(0.9, 0.8 - b / 1000.0, 0.5),
                                0.2 + w / 1000.0, 0.661};
          tiles.push_back({{"index", index++},
                           {"kind", "combination"},
                           {"levels", {0, 0, 0, 0}},
                           {"values", {r, gr, b, w}},
                           {"brdf", analytic_to_json(Brdf(ct))},
                           {"flags", index == 5 ? nlohmann::json({"saturated"}) : nlohmann::json::array()}});
        }
  tiles.push_back({{"index", index},
                   {"kind", "control"},
                   {"control", "base"},
                   {"values", {0, 0, 0, 0}},
                   {"flags", nlohmann::json::array()}});
  nlohmann::json m = {{"format", "biscale-measurements"},
                      {"version", 1},
                      {"inks", {{"channels", {"R", "G", "B", "W"}}, {"levels", 2}}},
                      {"provenance", {{"chart", "/lab/chart.json"}, {"session", "/lab/session"}}},
                      {"tiles", tiles}};
  json_util::write_file(dir / "measurements.json", m);
  GamutOptions o;
  const GamutInput in = read_measurements(dir.path(), o);
  EXPECT_EQ(in.inks.size(), 23u);  // 24 combinations, one flagged
  EXPECT_EQ(in.provenance["skipped_flagged"], 1);
  EXPECT_EQ(in.provenance["skipped_controls"], 1);
  EXPECT_EQ(in.provenance["chart"], "/lab/chart.json");
  EXPECT_EQ(in.samples[0].rows(), Eigen::Index(basis_fit_domain(o.basis).pair_count()));
  // Bad files name the tile and field.
  m["tiles"][2]["values"] = {0, 0, 300, 0};
  json_util::write_file(dir / "bad.json", m);
  EXPECT_NE(test::error_of([&] { read_measurements(dir / "bad.json", o); }).find("tiles[2]: field 'values'"),
            std::string::npos);
  m["tiles"][2]["values"] = m["tiles"][0]["values"];
  json_util::write_file(dir / "dup.json", m);
  EXPECT_NE(test::error_of([&] { read_measurements(dir / "dup.json", o); }).find("appears twice"), std::string::npos);
  EXPECT_NE(test::error_of([&] { read_measurements(dir / "none.json", o); }).find("file not found"), std::string::npos);
  // Channel names: a list of distinct names.
  m["tiles"][2]["values"] = {0, 0, 0, 255};  // as it was
  const auto refused = [&](const std::string& name, const nlohmann::json& channels) {
    m["inks"]["channels"] = channels;
    json_util::write_file(dir / name, m);
    return test::error_of([&] { read_measurements(dir / name, o); });
  };
  EXPECT_NE(refused("twice.json", {"R", "G", "R", "W"})
                .find("twice.json: inks.channels: ink channel 'R' is named twice (channels 0 and 2)"),
            std::string::npos);
  EXPECT_NE(refused("text.json", "RGBW").find("text.json: inks.channels: expected an array of names"),
            std::string::npos);
  EXPECT_NE(refused("numbers.json", {1, 2, 3, 4}).find("numbers.json: inks.channels: expected names, found 1"),
            std::string::npos);
}

TEST(Gamut, InkOrderIsLexicographicWithPrefixesFirst) {
  const InkOrder less;
  const std::vector<InkValues> sorted{{}, {0}, {0, 0, 0, 255}, {0, 1}, {200, 120, 30, 220}, {200, 121}, {255}};
  for (std::size_t a = 0; a < sorted.size(); ++a)
    for (std::size_t b = 0; b < sorted.size(); ++b)
      EXPECT_EQ(less(sorted[a], sorted[b]), a < b) << a << " against " << b;
}

}  // namespace
}  // namespace biscale::gamut
