#include "cli_util.hpp"

#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

namespace biscale::cli {

std::vector<double> parse_numbers(const std::string& text, std::size_t count, const std::string& option) {
  std::vector<double> values;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, end - start);
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v))
      throw UsageError(option + ": '" + item + "' is not a number (in '" + text + "')");
    values.push_back(v);
    start = end + 1;
  }
  if (values.size() != count)
    throw UsageError(option + ": expected " + std::to_string(count) + " comma-separated numbers, got '" + text + "'");
  return values;
}

std::pair<int, int> parse_int_range(const std::string& text, int lo, int hi, const std::string& option) {
  int a = 0, b = 0, used = 0;
  if (std::sscanf(text.c_str(), "%d..%d%n", &a, &b, &used) != 2 || used != int(text.size()) || a < lo || b > hi ||
      a > b)
    throw UsageError(option + ": expected MIN..MAX with " + std::to_string(lo) +
                     " <= MIN <= MAX <= " + std::to_string(hi) + ", got '" + text + "'");
  return {a, b};
}

Vec3 direction_from_angles(double theta, double phi, bool degrees, const std::string& option) {
  const double scale = degrees ? kPi / 180.0 : 1.0;
  if (theta * scale < 0.0 || theta * scale > 0.5 * kPi + 1e-12)
    throw UsageError(option + ": theta = " + std::to_string(theta) + (degrees ? " degrees" : " radians") +
                     " is outside the upper hemisphere [0, " + (degrees ? "90]" : "pi/2]"));
  return from_spherical(theta * scale, phi * scale);
}

Vec3 parse_direction(const std::string& text, bool degrees, const std::string& option) {
  const auto v = parse_numbers(text, 2, option);
  return direction_from_angles(v[0], v[1], degrees, option);
}

void require_finite_numbers(CLI::App& app) {
  const CLI::Validator finite(
      [](std::string& text) {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        return end != text.c_str() && !std::isfinite(v) ? text + " is not a finite number" : std::string();
      },
      "FINITE");
  for (CLI::Option* option : app.get_options())
    if (option->get_type_name().find("FLOAT") != std::string::npos) option->check(finite);
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) require_finite_numbers(*sub);
}

std::filesystem::path surface_folder(const std::string& arg) {
  std::filesystem::path dir(arg);
  if (!std::filesystem::exists(dir / "surface.json") && std::filesystem::exists(dir / "stage3" / "surface.json"))
    dir /= "stage3";
  if (!std::filesystem::exists(dir / "surface.json"))
    throw Error(arg + ": no surface.json here or in stage3/; run 'biscale map' through stage 3 first");
  return dir;
}

std::string run_input(const mapping::RunManifest& run, const std::filesystem::path& run_dir, const std::string& name,
                      const std::string& option) {
  const std::string& path = (name == "gamut" ? run.gamut : run.svbrdf).path;
  if (!std::filesystem::exists(path))
    throw Error((run_dir / "run.json").string() + ": inputs." + name + ".path: " + path +
                " (the run's input) is not there any more; give it with " + option);
  return path;
}

std::pair<int, int> parse_size(const std::string& text, const std::string& option, int max_side) {
  const std::size_t x = text.find('x');
  int w = 0, h = 0;
  const bool ok = x != std::string::npos && std::from_chars(text.data(), text.data() + x, w).ptr == text.data() + x &&
                  std::from_chars(text.data() + x + 1, text.data() + text.size(), h).ptr == text.data() + text.size();
  if (!ok || w <= 0 || h <= 0) throw UsageError(option + ": expected WIDTHxHEIGHT (e.g. 128x128), got '" + text + "'");
  if (w > max_side || h > max_side)
    throw UsageError(option + ": " + text + " has a side over " + std::to_string(max_side));
  return {w, h};
}

namespace {
double seconds_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
std::string clock_text(double s) {
  const long t = std::lround(std::max(0.0, s));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}
}  // namespace

ProgressBar::ProgressBar(const GlobalOptions& g, std::string what)
    : enabled_(!g.quiet), tty_(::isatty(STDERR_FILENO) != 0), what_(std::move(what)), start_(seconds_now()) {}

void ProgressBar::update(std::size_t done, std::size_t total) {
  if (!enabled_ || total == 0) return;
  if (first_done_ == std::size_t(-1)) {
    // The rate counts only work done by this run (a resume starts part way).
    first_done_ = done > 0 ? done - 1 : 0;
    start_ = seconds_now() - 1e-9;
  }
  const double elapsed = seconds_now() - start_;
  const double rate = double(done - first_done_) / std::max(elapsed, 1e-9);
  const double eta = rate > 0 ? double(total - done) / rate : 0.0;
  const int decile = int(10 * done / total);
  char line[160];
  constexpr int kWidth = 30;
  const int filled = int(kWidth * done / total);
  std::snprintf(line, sizeof line, "%s [%s%s] %zu/%zu  elapsed %s  ETA %s", what_.c_str(),
                std::string(std::size_t(filled), '#').c_str(), std::string(std::size_t(kWidth - filled), '.').c_str(),
                done, total, clock_text(elapsed).c_str(), clock_text(eta).c_str());
  if (tty_) {
    std::fprintf(stderr, "\r%s", line);
  } else if (decile != last_decile_) {
    std::fprintf(stderr, "%s\n", line);
  }
  last_decile_ = decile;
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (enabled_ && tty_) std::fprintf(stderr, "\n");
}

void info(const GlobalOptions& g, const std::string& line) {
  if (!g.quiet) std::cout << line << '\n';
}

void warn(const std::string& line) { std::cerr << "biscale: warning: " << line << '\n'; }

}  // namespace biscale::cli
