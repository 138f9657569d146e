#pragma once
// The one exception type biscale throws at its boundaries (files, options,
// user-supplied data). Its message is meant for the user: it names the file,
// the field and what was expected, so that the CLI can print it as one line.
#include <sstream>
#include <stdexcept>
#include <string>

namespace biscale {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// A number as an error message shows it: the shortest form a stream gives
/// (0.5, 1e+30, nan), not std::to_string's fixed six decimals.
inline std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace biscale
