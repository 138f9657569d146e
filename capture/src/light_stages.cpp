#include "biscale/capture/light_stages.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <istream>
#include <ostream>
#include <sstream>
#include <thread>

#include "biscale/core/error.hpp"

extern char** environ;

namespace biscale::capture {
namespace {

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4f", v);
  return buf;
}

std::string tail_of(const std::filesystem::path& file, std::size_t max_chars) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  if (text.size() > max_chars) text = "..." + text.substr(text.size() - max_chars);
  for (char& c : text)
    if (c == '\n') c = ' ';
  return text;
}

}  // namespace

std::string expand_stage_command(const std::string& command, std::size_t step, const Vec3& p) {
  std::string out;
  for (std::size_t k = 0; k < command.size(); ++k) {
    if (command[k] != '{') {
      out += command[k];
      continue;
    }
    const std::size_t end = command.find('}', k);
    const std::string name = end == std::string::npos ? "" : command.substr(k + 1, end - k - 1);
    if (name == "step")
      out += std::to_string(step);
    else if (name == "x")
      out += number(p.x());
    else if (name == "y")
      out += number(p.y());
    else if (name == "z")
      out += number(p.z());
    else
      throw Error("stage command: unknown placeholder '{" + name + "}' (known: {step}, {x}, {y}, {z})");
    k = end;
  }
  return out;
}

void CommandStageOptions::validate() const {
  if (command.empty()) throw Error("stage command: the command is empty");
  if (!(timeout_s > 0.0 && std::isfinite(timeout_s)))
    throw Error("stage command: the timeout must be positive and finite, not " + std::to_string(timeout_s) + " s");
  expand_stage_command(command, 0, Vec3::Zero());  // checks the placeholders now
}

CommandLightStage::CommandLightStage(CommandStageOptions options, std::unique_ptr<LightStage> then)
    : options_(std::move(options)), then_(std::move(then)) {
  options_.validate();
}

void CommandLightStage::move_to(std::size_t step, const Vec3& position_mm) {
  const std::string command = expand_stage_command(options_.command, step, position_mm);
  // The command's output goes to a temporary file, quoted back on failure.
  char log_name[] = "/tmp/biscale_stage_XXXXXX";
  const int log = ::mkstemp(log_name);
  if (log < 0) throw Error("stage command: cannot create a temporary file for its output");
  ::close(log);
  const std::filesystem::path log_path(log_name);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, log_name, O_WRONLY | O_TRUNC, 0600);
  posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);  // its own group: a timeout kills all of it
  posix_spawnattr_setpgroup(&attr, 0);
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, "/bin/sh", &files, &attr, const_cast<char**>(argv), environ);
  posix_spawn_file_actions_destroy(&files);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    std::filesystem::remove(log_path);
    throw Error("stage command: cannot start /bin/sh for '" + command + "'");
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(options_.timeout_s);
  int status = 0;
  while (true) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      const std::string out = tail_of(log_path, 300);
      std::filesystem::remove(log_path);
      throw Error("stage command at step " + std::to_string(step) + " timed out after " + number(options_.timeout_s) +
                  " s and was killed: '" + command + "'" + (out.empty() ? "" : "; it printed: " + out));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const std::string out = tail_of(log_path, 300);
  std::filesystem::remove(log_path);
  if (WIFSIGNALED(status))
    throw Error("stage command at step " + std::to_string(step) + " was killed by signal " +
                std::to_string(WTERMSIG(status)) + ": '" + command + "'");
  if (WEXITSTATUS(status) != 0)
    throw Error("stage command at step " + std::to_string(step) + " failed with exit status " +
                std::to_string(WEXITSTATUS(status)) + ": '" + command + "'" +
                (out.empty() ? "" : "; it printed: " + out));
  if (then_) then_->move_to(step, position_mm);
}

ManualLightStage::ManualLightStage(std::istream& in, std::ostream& out, std::unique_ptr<LightStage> then)
    : in_(in), out_(out), then_(std::move(then)) {}

void ManualLightStage::move_to(std::size_t step, const Vec3& p) {
  out_ << "step " << step << ": put the light's centre at x " << number(p.x()) << ", y " << number(p.y())
       << " mm (height " << number(p.z()) << " mm), then press Enter" << std::endl;
  std::string line;
  if (!std::getline(in_, line))
    throw Error("manual stage: input ended at step " + std::to_string(step) + " (the session can be resumed)");
  if (then_) then_->move_to(step, p);
}

}  // namespace biscale::capture
