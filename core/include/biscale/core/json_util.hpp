#pragma once
// Reading JSON manifests with errors that name the file and the field.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace biscale::json_util {

using nlohmann::json;

json parse_file(const std::filesystem::path& path);
json parse_text(const std::string& text, const std::string& where);

/// obj[key], which must exist; `where` names the file or object for errors.
const json& require(const json& obj, const std::string& key, const std::string& where);
std::string get_string(const json& obj, const std::string& key, const std::string& where);
double get_number(const json& obj, const std::string& key, const std::string& where, double min, double max);
long long get_integer(const json& obj, const std::string& key, const std::string& where, long long min, long long max);

/// Checks a versioned manifest's header: field 'format' must equal `format`
/// and field 'version' must be one this build reads (1..max_version); a newer
/// version asks the user to upgrade biscale.
void require_format(const json& obj, const std::string& format, int max_version, const std::string& where);

/// Pretty-printed with a trailing newline, written atomically.
void write_file(const std::filesystem::path& path, const json& value);

}  // namespace biscale::json_util
