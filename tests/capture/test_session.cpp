#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "../common/test_util.hpp"
#include "biscale/capture/session.hpp"
#include "biscale/capture/virtual_lab.hpp"
#include "biscale/core/json_util.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace biscale::capture {
namespace {

// A small chart and a rig that sees it: enough to exercise sessions quickly.
class SessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    charts::InkChartOptions o;
    o.inks = charts::InkSet::parse("R,G,B,W", 2);
    o.marker_px = 24;
    chart_ = charts::layout_ink_chart(o);
    charts::write_ink_chart(dir_ / "chart", chart_, false);
    rig_json_ = {
        {"format", "biscale-rig"},
        {"version", 1},
        {"camera",
         {{"width", 96},
          {"height", 96},
          {"fx", 300.0},
          {"fy", 300.0},
          {"cx", 47.5},
          {"cy", 47.5},
          {"distortion", {-0.05, 0.0, 0.0, 0.0, 0.0}},
          {"bit_depth", 12},
          {"response", {{"gamma", 1.5}}}}},
        {"camera_pose", {{"position_mm", {8.0, -20.0, 40.0}}, {"look_at_mm", {8.0, 8.0, 0.0}}}},
        {"light",
         {{"length_mm", 60.0},
          {"diameter_mm", 4.0},
          {"height_mm", 15.0},
          {"radiance", {1.0, 1.0, 1.0}},
          {"axis", {1.0, 0.0, 0.0}}}},
        {"trajectory", {{"start_mm", {8.0, -20.0}}, {"end_mm", {8.0, 40.0}}, {"steps", 10}}},
        {"exposures_s", {0.001, 0.004}},
        {"virtual", {{"inks", (test::samples_dir() / "inks" / "virtual_inks.json").string()}, {"sensitivity", 300.0}}}};
    write_rig(rig_json_);
  }
  void write_rig(const json& j) { json_util::write_file(dir_ / "rig.json", j); }

  SessionResult run(const fs::path& out, bool resume, const std::atomic<bool>* cancel = nullptr,
                    ProgressCallback progress = {}, std::function<std::uintmax_t(const fs::path&)> space = {}) {
    const Rig rig = read_rig(dir_ / "rig.json");
    const VirtualRig v = make_virtual_rig(rig, chart_, 5, "rig");
    SessionOptions o;
    o.out = out;
    o.resume = resume;
    o.context = {{"seed", 5}};
    o.cancel = cancel;
    o.progress = std::move(progress);
    o.free_space = std::move(space);
    return run_session(rig, v.response, *v.camera, *v.stage, o);
  }

  static void expect_same_frames(const fs::path& a, const fs::path& b, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) {
      char name[32];
      std::snprintf(name, sizeof name, "frames/frame_%05zu.exr", k);
      const SessionFrame fa = read_session_frame(a / name), fb = read_session_frame(b / name);
      EXPECT_EQ(fa.radiance, fb.radiance) << name;
      EXPECT_EQ(fa.valid, fb.valid) << name;
    }
  }

  test::TempDir dir_;
  charts::InkChart chart_;
  json rig_json_;
};

TEST_F(SessionTest, WritesFramesAndAManifest) {
  const SessionResult r = run(dir_ / "s", false);
  EXPECT_EQ(r.status, SessionStatus::complete);
  EXPECT_EQ(r.frames_taken, 10u);
  const json m = json_util::parse_file(dir_ / "s" / "session.json");
  EXPECT_EQ(m["status"], "complete");
  ASSERT_EQ(m["frames"].size(), 10u);
  EXPECT_EQ(m["frames"][3]["exposures_s"], json({0.001, 0.004}));
  EXPECT_EQ(m["camera"]["id"], "virtual");
  const SessionFrame f = read_session_frame(dir_ / "s" / "frames" / "frame_00004.exr");
  EXPECT_EQ(f.radiance.width, 96);
  EXPECT_EQ(f.attributes.at("biscale.frame"), "4");
  double sum = 0.0;
  for (float v : f.radiance.data) sum += v;
  EXPECT_GT(sum, 0.0);
}

// read_session: the one reader of session.json, and what it refuses.
TEST_F(SessionTest, ReadSessionChecksTheManifest) {
  run(dir_ / "s", false);
  const Session s = read_session(dir_ / "s");
  EXPECT_TRUE(s.complete());
  EXPECT_EQ(s.camera_id, "virtual");
  ASSERT_EQ(s.frames.size(), 10u);
  EXPECT_EQ(s.frames[4].file, dir_ / "s" / "frames" / "frame_00004.exr");
  EXPECT_EQ(s.rig.positions.size(), 10u);
  EXPECT_NEAR((s.frames[4].light_position_mm - s.rig.positions[4]).norm(), 0.0, 1e-12);
  const json good = json_util::parse_file(dir_ / "s" / "session.json");
  const auto refused = [&](const std::string& what, const json& m, const std::string& expected) {
    fs::create_directories(dir_ / what);
    json_util::write_file(dir_ / what / "session.json", m);
    const std::string e = test::error_of([&] { read_session(dir_ / what); });
    EXPECT_NE(e.find((dir_ / what / "session.json").string()), std::string::npos) << what << ": " << e;
    EXPECT_NE(e.find(expected), std::string::npos) << what << ": " << e;
  };
  json newer = good;
  newer["version"] = 2;
  refused("newer", newer, "version 2");
  for (const std::string name : {"../../etc/passwd", "/etc/passwd", "frames/../../x.exr"}) {
    json outside = good;
    outside["frames"][3]["file"] = name;
    refused("outside", outside, "frames[3]: file: '" + name + "' leaves the session folder");
  }
  json shuffled = good;
  std::swap(shuffled["frames"][1], shuffled["frames"][2]);
  refused("shuffled", shuffled, "frames[1]: index: expected 1");
  json extra = good;
  extra["frames"].push_back(good["frames"][0]);
  refused("extra", extra, "11 frames for the rig's 10 light positions");
  json status = good;
  status["status"] = "done";
  refused("status", status, "status: 'done'");
  EXPECT_NE(test::error_of([&] { read_session(dir_ / "nowhere"); }).find("not a capture session"), std::string::npos);
}

TEST_F(SessionTest, CancelledAndResumedEqualsUninterrupted) {
  run(dir_ / "full", false);
  std::atomic<bool> cancel{false};
  const SessionResult part =
      run(dir_ / "part", false, &cancel, [&](std::size_t done, std::size_t) { cancel = done >= 4; });
  EXPECT_EQ(part.status, SessionStatus::interrupted);
  EXPECT_EQ(part.frames_done, 4u);
  EXPECT_EQ(json_util::parse_file(dir_ / "part" / "session.json")["status"], "interrupted");
  const SessionResult rest = run(dir_ / "part", true);
  EXPECT_EQ(rest.status, SessionStatus::complete);
  EXPECT_EQ(rest.frames_taken, 6u);
  expect_same_frames(dir_ / "full", dir_ / "part", 10);
}

TEST_F(SessionTest, RefusesToMixSessionsAndChecksDiskSpace) {
  run(dir_ / "s", false);
  EXPECT_NE(test::error_of([&] { run(dir_ / "s", false); }).find("pass --resume"), std::string::npos);
  rig_json_["exposures_s"] = {0.001, 0.008};
  write_rig(rig_json_);
  EXPECT_NE(test::error_of([&] { run(dir_ / "s", true); }).find("captured with another rig"), std::string::npos);
  EXPECT_NE(test::error_of([&] { run(dir_ / "none", true); }).find("no session to resume"), std::string::npos);
  const std::string full =
      test::error_of([&] { run(dir_ / "t", false, nullptr, {}, [](const fs::path&) { return 1000u; }); });
  EXPECT_NE(full.find("needs about"), std::string::npos) << full;
  EXPECT_NE(full.find("but only 1 MiB are free"), std::string::npos) << full;
  std::ofstream(dir_ / "a_file") << "x";
  EXPECT_NE(test::error_of([&] { run(dir_ / "a_file" / "s", false); }).find("cannot create the session folder"),
            std::string::npos);
}

// A camera that fails at a given frame, like a disconnected device.
class FailingCamera : public Camera {
 public:
  FailingCamera(Camera& inner, int fail_at) : inner_(inner), fail_at_(fail_at) {}
  std::string id() const override { return inner_.id(); }
  nlohmann::json settings() const override { return inner_.settings(); }
  void set_exposure(double s) override { inner_.set_exposure(s); }
  RawFrame capture() override {
    if (shots_++ == fail_at_) throw Error("camera: timeout waiting for a frame");
    return inner_.capture();
  }

 private:
  Camera& inner_;
  int fail_at_, shots_ = 0;
};

TEST_F(SessionTest, ACameraErrorStopsCleanlyAndResumes) {
  run(dir_ / "full", false);
  const Rig rig = read_rig(dir_ / "rig.json");
  const VirtualRig v = make_virtual_rig(rig, chart_, 5, "rig");
  FailingCamera camera(*v.camera, 7);  // the second exposure of frame 3
  SessionOptions o;
  o.out = dir_ / "failed";
  o.context = {{"seed", 5}};
  const std::string e = test::error_of([&] { run_session(rig, v.response, camera, *v.stage, o); });
  EXPECT_NE(e.find("camera: timeout waiting for a frame (3 frames are complete; continue with --resume)"),
            std::string::npos)
      << e;
  const json m = json_util::parse_file(dir_ / "failed" / "session.json");
  EXPECT_EQ(m["status"], "interrupted");
  EXPECT_EQ(m["frames"].size(), 3u);
  EXPECT_FALSE(fs::exists(dir_ / "failed" / "frames" / "frame_00003.exr"));
  run(dir_ / "failed", true);
  expect_same_frames(dir_ / "full", dir_ / "failed", 10);
}

// The real thing: the biscale program killed by signals mid-session.
class SignalTest : public SessionTest {
 protected:
  pid_t spawn(const fs::path& out, bool resume) {
    const pid_t pid = fork();
    if (pid == 0) {
      std::vector<std::string> args{BISCALE_CLI,
                                    "--quiet",
                                    "--seed",
                                    "3",
                                    "capture",
                                    "--rig",
                                    (dir_ / "rig.json").string(),
                                    "--chart",
                                    (dir_ / "chart" / "chart.json").string(),
                                    "--out",
                                    out.string()};
      if (resume) args.push_back("--resume");
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    return pid;
  }
  static int wait_exit(pid_t pid) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  // Waits until the session has `n` complete frames listed.
  static void wait_for_frames(const fs::path& out, std::size_t n) {
    for (int i = 0; i < 2000; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      try {
        if (json_util::parse_file(out / "session.json")["frames"].size() >= n) return;
      } catch (const Error&) {
      }
    }
  }
};

TEST_F(SignalTest, KilledOrInterruptedSessionsResumeToTheSameFrames) {
  // A slower session, so that signals land mid-way.
  rig_json_["camera"]["width"] = 320;
  rig_json_["camera"]["height"] = 320;
  rig_json_["camera"]["fx"] = 1000.0;
  rig_json_["camera"]["cx"] = 159.5;
  rig_json_["camera"]["cy"] = 159.5;
  rig_json_["camera"]["fy"] = 1000.0;
  rig_json_["trajectory"]["steps"] = 40;
  write_rig(rig_json_);
  ASSERT_EQ(wait_exit(spawn(dir_ / "full", false)), 0);

  const pid_t killed = spawn(dir_ / "killed", false);
  wait_for_frames(dir_ / "killed", 3);
  ::kill(killed, SIGKILL);
  EXPECT_EQ(wait_exit(killed), 128 + SIGKILL);
  const std::size_t listed = json_util::parse_file(dir_ / "killed" / "session.json")["frames"].size();
  EXPECT_GE(listed, 3u);
  EXPECT_LT(listed, 40u) << "the session finished before the signal; make it slower";
  EXPECT_EQ(wait_exit(spawn(dir_ / "killed", true)), 0);

  const pid_t interrupted = spawn(dir_ / "interrupted", false);
  wait_for_frames(dir_ / "interrupted", 2);
  ::kill(interrupted, SIGINT);
  EXPECT_EQ(wait_exit(interrupted), 130);  // a clean stop after the current frame
  EXPECT_EQ(json_util::parse_file(dir_ / "interrupted" / "session.json")["status"], "interrupted");
  EXPECT_EQ(wait_exit(spawn(dir_ / "interrupted", true)), 0);

  expect_same_frames(dir_ / "full", dir_ / "killed", 40);
  expect_same_frames(dir_ / "full", dir_ / "interrupted", 40);
}

TEST(Session, OptionsAreValidatedByField) {
  SessionOptions o;
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "out (the session folder) is empty",
                      test::error_of([&] { o.validate(); }));
  o.out = "somewhere";
  EXPECT_EQ(test::error_of([&] { o.validate(); }), "no error");
  o.hdr.dark = 0.99;
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "dark = 0.99", test::error_of([&] { o.validate(); }));
  o.hdr = {};
  o.context = nlohmann::json::array();
  EXPECT_PRED_FORMAT2(::testing::IsSubstring, "context must be a JSON object", test::error_of([&] { o.validate(); }));
}

}  // namespace
}  // namespace biscale::capture
