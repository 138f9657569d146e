#pragma once
// What output files record about how they were made.
#include <filesystem>
#include <string>

namespace biscale {

/// The current time, UTC, as ISO 8601 ("2026-12-13T10:29:09Z").
std::string utc_timestamp();

/// The SHA-256 of a file's bytes, 64 lowercase hex digits (read in blocks);
/// throws biscale::Error naming the file when it cannot be read.
std::string sha256_of_file(const std::filesystem::path& path);

}  // namespace biscale
