#pragma once
// Shared pieces of the biscale command line.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "biscale/core/error.hpp"
#include "biscale/core/geometry.hpp"
#include "biscale/mapping/run_manifest.hpp"

namespace biscale::cli {

/// Options every command shares.
struct GlobalOptions {
  int threads = 0;  ///< 0: all cores
  bool quiet = false;
  std::uint64_t seed = 1;  ///< for every randomized step
};

/// A malformed option value: the CLI reports it like a parse error (exit 2).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Ends the program with `code` after printing `message` on stderr (used for
/// an interrupted capture: 130, like a shell).
class ExitRequest : public std::runtime_error {
 public:
  ExitRequest(int code, const std::string& message) : std::runtime_error(message), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

/// A progress bar with ETA on stderr: redrawn in place on a terminal, a line
/// every 10% otherwise (logs), nothing with --quiet.
class ProgressBar {
 public:
  ProgressBar(const GlobalOptions& g, std::string what);
  void update(std::size_t done, std::size_t total);
  void finish();

 private:
  bool enabled_, tty_;
  std::string what_;
  double start_;
  std::size_t first_done_ = std::size_t(-1);
  int last_decile_ = -1;
};

/// Runs `check` (an options struct's validate(), a parser of an option's
/// text): what it refuses is a usage error (exit 2), with its message.
template <typename Check>
void as_usage(const Check& check) {
  try {
    check();
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
}

/// Parses "a,b,..." into exactly `count` numbers; `option` names the option.
std::vector<double> parse_numbers(const std::string& text, std::size_t count, const std::string& option);
/// The direction of (theta, phi), in radians unless `degrees`; theta must be
/// in the upper hemisphere.
Vec3 direction_from_angles(double theta, double phi, bool degrees, const std::string& option);
/// Parses "THETA,PHI" into a direction.
Vec3 parse_direction(const std::string& text, bool degrees, const std::string& option);
/// Every floating-point option of `app` and its subcommands refuses NaN and
/// infinite values (a usage error): range checks alone let NaN through.
void require_finite_numbers(CLI::App& app);

/// Parses "MIN..MAX", lo <= MIN <= MAX <= hi (a usage error otherwise).
std::pair<int, int> parse_int_range(const std::string& text, int lo, int hi, const std::string& option);
/// Parses "WxH", each side 1 to max_side (a usage error otherwise).
std::pair<int, int> parse_size(const std::string& text, const std::string& option, int max_side = 65536);

/// The surface folder that `arg` names: itself, or the stage3/ of a
/// 'biscale map' run folder; throws biscale::Error when it is neither.
std::filesystem::path surface_folder(const std::string& arg);
/// Where the input `name` ("svbrdf" or "gamut") of the run in `run_dir` was,
/// as `run` (its manifest) records it; throws biscale::Error when it is not
/// there any more, suggesting `option` to give it.
std::string run_input(const mapping::RunManifest& run, const std::filesystem::path& run_dir, const std::string& name,
                      const std::string& option);

/// Informational output (suppressed by --quiet); results go to std::cout.
void info(const GlobalOptions& g, const std::string& line);
/// Warnings always go to stderr.
void warn(const std::string& line);

void add_brdf_commands(CLI::App& app, const GlobalOptions& g);
void add_svbrdf_commands(CLI::App& app, const GlobalOptions& g);
void add_chart_commands(CLI::App& app, const GlobalOptions& g);
void add_capture_commands(CLI::App& app, const GlobalOptions& g);
void add_reconstruct_commands(CLI::App& app, const GlobalOptions& g);
void add_gamut_commands(CLI::App& app, const GlobalOptions& g);
void add_map_commands(CLI::App& app, const GlobalOptions& g);
void add_print_commands(CLI::App& app, const GlobalOptions& g);
void add_render_commands(CLI::App& app, const GlobalOptions& g);
void add_report_commands(CLI::App& app, const GlobalOptions& g);

}  // namespace biscale::cli
