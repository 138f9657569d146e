#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <sstream>

#include "../common/test_util.hpp"
#include "biscale/capture/light_stages.hpp"

namespace biscale::capture {
namespace {

// Records the moves it is asked for.
struct RecordingStage : LightStage {
  std::vector<std::size_t>* steps;
  explicit RecordingStage(std::vector<std::size_t>* s) : steps(s) {}
  std::string id() const override { return "recording"; }
  void move_to(std::size_t step, const Vec3&) override { steps->push_back(step); }
};

TEST(CommandLightStage, RunsTheCommandPerStepThenTheNextStage) {
  test::TempDir dir;
  const auto log = dir / "moves.txt";
  std::vector<std::size_t> steps;
  CommandLightStage stage({"echo {step} {x} {y} {z} >> '" + log.string() + "'", 10.0},
                          std::make_unique<RecordingStage>(&steps));
  stage.move_to(0, Vec3(56.4, -80.0, 50.0));
  stage.move_to(1, Vec3(56.4, -75.5, 50.0));
  std::ifstream in(log);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), "0 56.4000 -80.0000 50.0000\n1 56.4000 -75.5000 50.0000\n");
  EXPECT_EQ(steps, (std::vector<std::size_t>{0, 1}));
}

TEST(CommandLightStage, ReportsFailingAndHangingCommands) {
  CommandLightStage failing({"echo controller not homed >&2; exit 3", 10.0});
  const std::string e = test::error_of([&] { failing.move_to(4, Vec3::Zero()); });
  EXPECT_NE(e.find("stage command at step 4 failed with exit status 3"), std::string::npos) << e;
  EXPECT_NE(e.find("it printed: controller not homed"), std::string::npos) << e;

  CommandLightStage hanging({"sleep 30; echo never", 0.3});
  const auto t0 = std::chrono::steady_clock::now();
  const std::string h = test::error_of([&] { hanging.move_to(2, Vec3::Zero()); });
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(h.find("step 2 timed out after 0.3000 s and was killed"), std::string::npos) << h;
  EXPECT_LT(waited, 5.0);  // the sleeping child was killed, not waited for

  CommandLightStage signalled({"kill -TERM $$", 10.0});
  EXPECT_NE(test::error_of([&] { signalled.move_to(0, Vec3::Zero()); }).find("killed by signal 15"), std::string::npos);

  EXPECT_NE(test::error_of([] {
              CommandLightStage({"move {speed}", 1.0});
            }).find("unknown placeholder '{speed}'"),
            std::string::npos);
  EXPECT_NE(test::error_of([] { CommandLightStage({"", 1.0}); }).find("empty"), std::string::npos);
}

TEST(ManualLightStage, PromptsAndWaitsForTheOperator) {
  std::istringstream in("\n\n");
  std::ostringstream out;
  std::vector<std::size_t> steps;
  ManualLightStage stage(in, out, std::make_unique<RecordingStage>(&steps));
  stage.move_to(0, Vec3(1, 2, 50));
  stage.move_to(1, Vec3(1, 3, 50));
  EXPECT_NE(out.str().find("step 1: put the light's centre at x 1.0000, y 3.0000 mm"), std::string::npos);
  EXPECT_EQ(steps.size(), 2u);
  EXPECT_NE(test::error_of([&] { stage.move_to(2, Vec3::Zero()); }).find("input ended at step 2"), std::string::npos);
}

TEST(CommandLightStage, OptionsAreValidated) {
  EXPECT_NO_THROW((CommandStageOptions{"true {y}", 1.0}.validate()));
  EXPECT_THROW((CommandStageOptions{"", 1.0}.validate()), Error);
  EXPECT_THROW((CommandStageOptions{"move {w}", 1.0}.validate()), Error);
  EXPECT_THROW((CommandStageOptions{"true", 0.0}.validate()), Error);
}

}  // namespace
}  // namespace biscale::capture
