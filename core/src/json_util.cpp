#include "biscale/core/json_util.hpp"

#include <cmath>
#include <sstream>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"

namespace biscale::json_util {

json parse_text(const std::string& text, const std::string& where) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse errors, and numbers beyond a double's range
    throw Error(where + ": invalid JSON (" + e.what() + ")");
  }
}

json parse_file(const std::filesystem::path& path) { return parse_text(read_text_file(path), path.string()); }

const json& require(const json& obj, const std::string& key, const std::string& where) {
  if (!obj.is_object()) throw Error(where + ": expected a JSON object");
  const auto it = obj.find(key);
  if (it == obj.end()) throw Error(where + ": missing field '" + key + "'");
  return *it;
}

std::string get_string(const json& obj, const std::string& key, const std::string& where) {
  const json& v = require(obj, key, where);
  if (!v.is_string()) throw Error(where + ": field '" + key + "' must be a string");
  return v.get<std::string>();
}

double get_number(const json& obj, const std::string& key, const std::string& where, double min, double max) {
  const json& v = require(obj, key, where);
  if (!v.is_number()) throw Error(where + ": field '" + key + "' must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d) || d < min || d > max)
    throw Error(where + ": field '" + key + "' = " + number_text(d) + " is outside [" + number_text(min) + ", " +
                number_text(max) + "]");
  return d;
}

long long get_integer(const json& obj, const std::string& key, const std::string& where, long long min, long long max) {
  const json& v = require(obj, key, where);
  if (!v.is_number_integer()) throw Error(where + ": field '" + key + "' must be an integer");
  const long long i = v.get<long long>();
  if (i < min || i > max)
    throw Error(where + ": field '" + key + "' = " + std::to_string(i) + " is outside [" + std::to_string(min) + ", " +
                std::to_string(max) + "]");
  return i;
}

void require_format(const json& obj, const std::string& format, int max_version, const std::string& where) {
  if (get_string(obj, "format", where) != format)
    throw Error(where + ": not a " + format + " file (field 'format' must be \"" + format + "\")");
  const long long version = get_integer(obj, "version", where, 1, 1 << 30);
  if (version > max_version)
    throw Error(where + ": " + format + " version " + std::to_string(version) +
                " is newer than this biscale (reads up to " + std::to_string(max_version) + "); upgrade biscale");
}

void write_file(const std::filesystem::path& path, const json& value) {
  write_text_atomically(path, value.dump(2) + "\n");
}

}  // namespace biscale::json_util
