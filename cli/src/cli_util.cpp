#include "cli_util.hpp"

#include <charconv>
#include <cmath>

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

std::pair<int, int> parse_size(const std::string& text, const std::string& option) {
  const std::size_t x = text.find('x');
  int w = 0, h = 0;
  const bool ok = x != std::string::npos && std::from_chars(text.data(), text.data() + x, w).ptr == text.data() + x &&
                  std::from_chars(text.data() + x + 1, text.data() + text.size(), h).ptr == text.data() + text.size();
  if (!ok || w <= 0 || h <= 0) throw UsageError(option + ": expected WIDTHxHEIGHT (e.g. 128x128), got '" + text + "'");
  return {w, h};
}

void info(const GlobalOptions& g, const std::string& line) {
  if (!g.quiet) std::cout << line << '\n';
}

void warn(const std::string& line) { std::cerr << "biscale: warning: " << line << '\n'; }

}  // namespace biscale::cli
