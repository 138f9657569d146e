#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"

namespace fs = std::filesystem;

namespace biscale {
namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("biscale_atomic_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A process id that no longer runs: a child that has exited and been reaped.
pid_t dead_pid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  return child;
}

TEST(AtomicFile, AFailedWriteLeavesTheOldOutput) {
  const fs::path d = fresh_dir("fail");
  write_text_atomically(d / "a.txt", "old");
  EXPECT_THROW(write_file_atomically(d / "a.txt",
                                     [](const fs::path& tmp) {
                                       write_text_atomically(tmp, "half");
                                       throw Error("disk full");
                                     }),
               Error);
  EXPECT_EQ(read_text_file(d / "a.txt"), "old");
  // Nothing is left beside it.
  EXPECT_EQ(std::distance(fs::directory_iterator(d), fs::directory_iterator()), 1);
  fs::remove_all(d);
}

TEST(AtomicFile, DirectoriesAreReplacedWholeOrNotAtAll) {
  const fs::path d = fresh_dir("dir");
  const fs::path out = d / "run";
  write_directory_atomically(out, false, [](const fs::path& tmp) { write_text_atomically(tmp / "x", "1"); });
  EXPECT_THROW(write_directory_atomically(out, false, [](const fs::path&) {}), Error);
  EXPECT_THROW(write_directory_atomically(out, true,
                                          [](const fs::path& tmp) {
                                            write_text_atomically(tmp / "x", "2");
                                            throw std::runtime_error("killed");
                                          }),
               std::runtime_error);
  EXPECT_EQ(read_text_file(out / "x"), "1");
  write_directory_atomically(out, true, [](const fs::path& tmp) { write_text_atomically(tmp / "y", "3"); });
  EXPECT_FALSE(fs::exists(out / "x"));
  EXPECT_EQ(read_text_file(out / "y"), "3");
  EXPECT_EQ(std::distance(fs::directory_iterator(d), fs::directory_iterator()), 1);  // no temporaries left
  fs::remove_all(d);
}

// What a killed writer left is removed by the next write of the same name;
// a live writer's temporaries, and other names' stay.
TEST(AtomicFile, StaleTemporariesOfKilledWritersAreRemoved) {
  const fs::path d = fresh_dir("stale");
  const std::string dead = std::to_string(dead_pid()), alive = std::to_string(::getppid());
  for (const std::string& name : {"run.tmp-" + dead + "-0", "run.tmp-" + dead + "-7", "run.tmp-" + alive + "-0",
                                  "other.tmp-" + dead + "-0", std::string("run.tmp-x-0")})
    fs::create_directories(d / name / "inside");
  write_text_atomically(d / ("f.txt.tmp-" + dead + "-3"), "left by a kill");
  write_directory_atomically(d / "run", false, [](const fs::path& tmp) { write_text_atomically(tmp / "x", "1"); });
  write_text_atomically(d / "f.txt", "new");
  EXPECT_FALSE(fs::exists(d / ("run.tmp-" + dead + "-0")));
  EXPECT_FALSE(fs::exists(d / ("run.tmp-" + dead + "-7")));
  EXPECT_FALSE(fs::exists(d / ("f.txt.tmp-" + dead + "-3")));
  EXPECT_TRUE(fs::exists(d / ("run.tmp-" + alive + "-0")));
  EXPECT_TRUE(fs::exists(d / ("other.tmp-" + dead + "-0")));
  EXPECT_TRUE(fs::exists(d / "run.tmp-x-0"));
  EXPECT_EQ(read_text_file(d / "f.txt"), "new");
  fs::remove_all(d);
}

}  // namespace
}  // namespace biscale
