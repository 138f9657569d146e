#include "biscale/core/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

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

// Removes temporaries of `path` that a killed writer left: siblings named
// `path.tmp-PID-N` whose process no longer exists. A live writer's, ours
// included, are left alone.
void remove_stale_temporaries(const fs::path& path) {
  const fs::path parent = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  const std::string prefix = path.filename().string() + ".tmp-";
  std::error_code ec;
  std::vector<fs::path> stale;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const char* first = name.data() + prefix.size();
    const char* last = name.data() + name.size();
    long pid = 0;
    const auto [ptr, err] = std::from_chars(first, last, pid);
    if (err != std::errc() || ptr == first || ptr == last || *ptr != '-' || pid <= 0) continue;
    if (::kill(pid_t(pid), 0) == -1 && errno == ESRCH) stale.push_back(it->path());
  }
  for (const fs::path& p : stale) fs::remove_all(p, ec);
}

// Flushes a file, or a directory's entries, to the disk: a rename is only
// as durable as what it names.
void sync_path(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(path.string() + ": cannot open to flush it to disk: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int saved = errno;
  ::close(fd);
  // Some file systems cannot sync a directory; that loses nothing here.
  if (rc != 0 && saved != EINVAL && saved != EROFS)
    throw Error(path.string() + ": cannot flush to disk: " + std::strerror(saved));
}

void sync_tree(const fs::path& dir) {
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_regular_file() || it->is_directory()) sync_path(it->path());
  if (ec) throw Error(dir.string() + ": cannot list the finished output: " + ec.message());
  sync_path(dir);
}

void sync_parent(const fs::path& path) { sync_path(path.parent_path().empty() ? fs::path(".") : path.parent_path()); }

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
  remove_stale_temporaries(path);
  const fs::path tmp = temporary_sibling(path);
  try {
    write(tmp);
    sync_path(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  rename_into_place(tmp, path);
  sync_parent(path);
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
  remove_stale_temporaries(dir);
  const fs::path tmp = temporary_sibling(dir);
  fs::create_directory(tmp, ec);
  if (ec) throw Error(tmp.string() + ": cannot create directory: " + ec.message());
  try {
    write(tmp);
    sync_tree(tmp);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  if (!exists) {
    rename_into_place(tmp, dir);
  } else if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) == 0) {
    // One atomic swap: `dir` holds the old output or the new one, never neither.
    fs::remove_all(tmp, ec);
  } else if (errno == EINVAL || errno == ENOSYS) {
    // A file system without the swap: move the old output aside first, so
    // that a failure leaves it intact (under its temporary name after a kill).
    const fs::path old = temporary_sibling(dir);
    fs::rename(dir, old, ec);
    if (ec) {
      fs::remove_all(tmp, ec);
      throw Error(dir.string() + ": cannot replace the existing output: " + ec.message());
    }
    rename_into_place(tmp, dir);
    fs::remove_all(old, ec);
  } else {
    const int saved = errno;
    fs::remove_all(tmp, ec);
    throw Error(dir.string() + ": cannot replace the existing output: " + std::strerror(saved));
  }
  sync_parent(dir);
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
