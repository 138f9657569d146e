#pragma once
// Light-stage backends for real rigs: a user-given command per position
// (to drive any motion controller) and a manual stage that waits for the
// operator. Both can be chained in front of another stage (e.g. the virtual
// one, for a dry run of the motion control with the virtual lab).
#include <iosfwd>
#include <memory>
#include <string>

#include "biscale/capture/devices.hpp"

namespace biscale::capture {

struct CommandStageOptions {
  /// Run by /bin/sh -c at every step with {step}, {x}, {y}, {z} replaced by
  /// the step index and the tube centre in millimetres, e.g.
  /// "stagectl move --y {y} --wait".
  std::string command;
  double timeout_s = 120.0;
  /// Throws biscale::Error for an empty command, an unknown placeholder or a
  /// timeout that is not positive.
  void validate() const;
};

/// Throws biscale::Error from move_to when the command exits non-zero (with
/// the end of its output), is killed by a signal, or outlives the timeout
/// (its whole process group is then killed).
class CommandLightStage : public LightStage {
 public:
  /// Throws biscale::Error for an empty command, an unknown {placeholder} or
  /// a non-positive timeout.
  explicit CommandLightStage(CommandStageOptions options, std::unique_ptr<LightStage> then = nullptr);
  std::string id() const override { return "command"; }
  void move_to(std::size_t step, const Vec3& position_mm) override;

 private:
  CommandStageOptions options_;
  std::unique_ptr<LightStage> then_;
};

/// Prints where to put the light on `out` and waits for a line on `in`;
/// end of input is an error (the operator went away).
class ManualLightStage : public LightStage {
 public:
  ManualLightStage(std::istream& in, std::ostream& out, std::unique_ptr<LightStage> then = nullptr);
  std::string id() const override { return "manual"; }
  void move_to(std::size_t step, const Vec3& position_mm) override;

 private:
  std::istream& in_;
  std::ostream& out_;
  std::unique_ptr<LightStage> then_;
};

/// The command with its placeholders replaced (exposed for tests and logs).
std::string expand_stage_command(const std::string& command, std::size_t step, const Vec3& position_mm);

}  // namespace biscale::capture
