#include "biscale/core/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>

#include "biscale/core/error.hpp"

namespace fs = std::filesystem;

namespace biscale {
namespace {

// Unique within the process (counter) and across processes (pid), so that
// concurrent writers never share a temporary.
fs::path temporary_sibling(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  fs::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  return tmp;
}

void create_parent(const fs::path& path) {
  const fs::path parent = path.parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw Error(parent.string() + ": cannot create directory: " + ec.message());
}

void rename_into_place(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) {
    fs::remove_all(from, ec);
    throw Error(to.string() + ": cannot move the finished output into place: " + ec.message());
  }
}

}  // namespace

void write_file_atomically(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  create_parent(path);
  const fs::path tmp = temporary_sibling(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  rename_into_place(tmp, path);
}

void write_text_atomically(const fs::path& path, const std::string& text) {
  write_file_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.close();
    if (!out) throw Error(path.string() + ": write failed");
  });
}

void write_directory_atomically(const fs::path& dir, bool overwrite,
                                const std::function<void(const fs::path&)>& write) {
  std::error_code ec;
  const bool exists = fs::exists(dir, ec);
  if (exists && !overwrite) throw Error(dir.string() + ": already exists; choose another output or pass --overwrite");
  if (exists && !fs::is_directory(dir)) throw Error(dir.string() + ": exists and is not a directory");
  create_parent(dir);
  const fs::path tmp = temporary_sibling(dir);
  fs::create_directory(tmp, ec);
  if (ec) throw Error(tmp.string() + ": cannot create directory: " + ec.message());
  try {
    write(tmp);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  if (exists) {
    // Move the old output aside first so that a failure leaves it intact.
    const fs::path old = temporary_sibling(dir);
    fs::rename(dir, old, ec);
    if (ec) {
      fs::remove_all(tmp, ec);
      throw Error(dir.string() + ": cannot replace the existing output: " + ec.message());
    }
    rename_into_place(tmp, dir);
    fs::remove_all(old, ec);
  } else {
    rename_into_place(tmp, dir);
  }
}

std::string read_text_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error(path.string() + ": read failed");
  return ss.str();
}

}  // namespace biscale
