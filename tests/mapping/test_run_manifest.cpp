#include <gtest/gtest.h>

#include <fstream>

#include "../common/test_util.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/mapping/run_manifest.hpp"

namespace biscale::mapping {
namespace {

using nlohmann::json;

RunManifest sample_run() {
  RunManifest run;
  run.svbrdf = {"/lab/bricks", "1a2b3c4d"};
  run.gamut = {"/lab/inks.gamut", "5e6f7a8b"};
  run.options = {{"n_h", 5}, {"seed", 7}, {"height_margin", "inf"}};
  RunStage& brdf = run.stages["brdf"];
  brdf.pixels = 64;
  brdf.pixels_mapped = 64;
  brdf.clusters = 4;
  brdf.height_refits = 3;
  brdf.own_heights = 1;
  brdf.error_mapped = {0.25, 0.24, 0.28, 0.31};
  brdf.error_printed = {0.26, 0.25, 0.29, 0.33};
  brdf.seconds = 32.5;
  brdf.times = {0.1, 26.7, 4.9, 1.1};
  brdf.finished = "2026-12-17T10:00:00Z";
  RunStage& surface = run.stages["surface"];
  surface.pixels = 64;
  surface.neighbours = 1;
  surface.error_before = {0.27, 0.26, 0.3, 0.35};
  surface.error_mapped = {0.26, 0.25, 0.29, 0.34};
  surface.error_printed = {0.265, 0.255, 0.295, 0.345};
  surface.limits = {0.19, 0.03, 0, 2};
  surface.seconds = 43.4;
  surface.finished = "2026-12-17T10:05:00Z";
  run.created = "2026-12-17T09:59:00Z";
  run.software = "biscale 0.1.0";
  return run;
}

void expect_same(const ErrorDistribution& a, const ErrorDistribution& b) {
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.median, b.median);
  EXPECT_EQ(a.p95, b.p95);
  EXPECT_EQ(a.max, b.max);
}

TEST(RunManifest, RoundTripsEveryField) {
  test::TempDir dir;
  const RunManifest run = sample_run();
  write_run_manifest(dir.path(), run);
  const RunManifest back = read_run_manifest(dir.path());
  EXPECT_EQ(back.svbrdf.path, run.svbrdf.path);
  EXPECT_EQ(back.svbrdf.fingerprint, run.svbrdf.fingerprint);
  EXPECT_EQ(back.gamut.path, run.gamut.path);
  EXPECT_EQ(back.gamut.fingerprint, run.gamut.fingerprint);
  EXPECT_EQ(back.options, run.options);
  EXPECT_EQ(back.created, run.created);
  EXPECT_EQ(back.software, run.software);
  ASSERT_EQ(back.stages.size(), 2u);
  const RunStage &b = back.stages.at("brdf"), &want_b = run.stages.at("brdf");
  EXPECT_EQ(b.pixels, want_b.pixels);
  EXPECT_EQ(b.pixels_mapped, want_b.pixels_mapped);
  EXPECT_EQ(b.clusters, want_b.clusters);
  EXPECT_EQ(b.height_refits, want_b.height_refits);
  EXPECT_EQ(b.own_heights, want_b.own_heights);
  expect_same(b.error_mapped, want_b.error_mapped);
  expect_same(b.error_printed, want_b.error_printed);
  EXPECT_EQ(b.seconds, want_b.seconds);
  EXPECT_EQ(b.times.representatives, want_b.times.representatives);
  EXPECT_EQ(b.times.members, want_b.times.members);
  EXPECT_EQ(b.finished, want_b.finished);
  const RunStage &s = back.stages.at("surface"), &want_s = run.stages.at("surface");
  EXPECT_EQ(s.neighbours, 1);
  expect_same(s.error_before, want_s.error_before);
  expect_same(s.error_printed, want_s.error_printed);
  EXPECT_EQ(s.limits.steepest_rad, want_s.limits.steepest_rad);
  EXPECT_EQ(s.limits.wide_patches, want_s.limits.wide_patches);
  EXPECT_EQ(s.seconds, want_s.seconds);
  // Written as docs/formats.md describes it.
  const json j = json_util::parse_file(dir / "run.json");
  EXPECT_EQ(j["format"], "biscale-run");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["stages"]["brdf"]["seconds"]["designs"], 4.9);
  EXPECT_EQ(j["stages"]["surface"]["limits"]["steep_facets"], 0);
  EXPECT_EQ(j["stages"]["surface"]["done"], true);
  EXPECT_FALSE(j["stages"]["surface"].contains("clusters"));
}

TEST(RunManifest, DamagedManifestsNameTheFileAndField) {
  test::TempDir dir;
  write_run_manifest(dir.path(), sample_run());
  const json good = json_util::parse_file(dir / "run.json");
  const auto error_with = [&](const std::function<void(json&)>& edit) {
    json j = good;
    edit(j);
    json_util::write_file(dir / "run.json", j);
    return test::error_of([&] { read_run_manifest(dir.path()); });
  };
  const std::string file = (dir / "run.json").string();
  EXPECT_EQ(error_with([](json& j) { j["inputs"] = "bricks"; }), file + ": inputs: expected a JSON object");
  EXPECT_EQ(error_with([](json& j) { j["inputs"]["gamut"].erase("fingerprint"); }),
            file + ": inputs.gamut: missing field 'fingerprint'");
  EXPECT_EQ(error_with([](json& j) { j["inputs"]["svbrdf"]["path"] = 3; }),
            file + ": inputs.svbrdf: field 'path' must be a string");
  EXPECT_EQ(error_with([](json& j) { j["version"] = 2; }),
            file + ": biscale-run version 2 is newer than this biscale (reads up to 1); upgrade biscale");
  EXPECT_EQ(error_with([](json& j) { j["stages"]["polish"] = j["stages"]["brdf"]; }),
            file + ": stages.polish: not a stage (expected brdf, frames or surface)");
  EXPECT_EQ(error_with([](json& j) { j["stages"]["brdf"]["done"] = "yes"; }),
            file + ": stages.brdf: field 'done' must be true or false");
  EXPECT_EQ(error_with([](json& j) { j["stages"]["brdf"]["clusters"] = -4; }),
            file + ": stages.brdf: field 'clusters' = -4 is outside [0, 9223372036854775807]");
  EXPECT_EQ(error_with([](json& j) { j["stages"]["surface"]["error_before"]["p95"] = "high"; }),
            file + ": stages.surface.error_before: field 'p95' must be a number");
  EXPECT_EQ(error_with([](json& j) { j["stages"]["frames"] = 1; }), file + ": stages.frames: expected a JSON object");
  EXPECT_EQ(error_with([](json& j) { j["options"] = json::array(); }), file + ": options: expected a JSON object");
  // A stage recorded as not done is one still to run.
  json unfinished = good;
  unfinished["stages"]["brdf"]["done"] = false;
  unfinished["stages"]["brdf"].erase("pixels");
  json_util::write_file(dir / "run.json", unfinished);
  const RunManifest run = read_run_manifest(dir.path());
  EXPECT_FALSE(run.stages.contains("brdf"));
  EXPECT_TRUE(run.stages.contains("surface"));
  std::ofstream(dir / "run.json") << "{\"format\": \"biscale-run\", ";
  EXPECT_NE(test::error_of([&] { read_run_manifest(dir.path()); }).find(file + ": invalid JSON"), std::string::npos);
  EXPECT_EQ(test::error_of([&] { read_run_manifest(dir / "elsewhere"); }),
            (dir / "elsewhere").string() + ": not a biscale run folder (no run.json)");
}

}  // namespace
}  // namespace biscale::mapping
