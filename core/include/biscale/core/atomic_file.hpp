#pragma once
// Outputs are never left half-written: they are produced under a temporary
// name next to their destination (`NAME.tmp-PID-N`), flushed to disk, and
// renamed into place only when complete. Temporaries that a killed writer
// left (their process gone) are removed by the next write of the same name.
#include <filesystem>
#include <functional>
#include <string>

namespace biscale {

/// Calls `write(tmp)` with a temporary path in the destination's directory,
/// then renames it onto `path`. If `write` throws, the temporary is removed
/// and `path` is untouched. Parent directories are created.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(const std::filesystem::path&)>& write);

/// Writes a text file atomically.
void write_text_atomically(const std::filesystem::path& path, const std::string& text);

/// Like write_file_atomically, for a whole directory. An existing `dir` is
/// replaced only when `overwrite` is true (swapped with the new one in one
/// step, renameat2's RENAME_EXCHANGE, where the file system allows);
/// otherwise it is an error.
void write_directory_atomically(const std::filesystem::path& dir, bool overwrite,
                                const std::function<void(const std::filesystem::path&)>& write);

/// Reads a whole file; throws biscale::Error naming the file on failure.
std::string read_text_file(const std::filesystem::path& path);

}  // namespace biscale
