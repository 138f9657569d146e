#pragma once
// The one exception type biscale throws at its boundaries (files, options,
// user-supplied data). Its message is meant for the user: it names the file,
// the field and what was expected, so that the CLI can print it as one line.
#include <stdexcept>
#include <string>

namespace biscale {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace biscale
