// The output file's run lock (file_lock.hpp): a second writer, in another process or in
// this one, is refused before it can truncate the file; the lock goes with its holder,
// also when the holder dies without cleaning up.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>

#include "../support.hpp"
#include "engine/io/file_lock.hpp"
#include "lock_holder.hpp"
#include "engine/core/types.hpp"

namespace fs = std::filesystem;
using lpm::FileLock;

using lpm::test::TempDir;

namespace {

// A child process that takes the lock and holds it until killed.
pid_t holder(const std::string& path) {
  return lpm::test::hold_in_child([&] { return FileLock(path); });
}

}  // namespace

TEST_SUITE("file_lock") {

TEST_CASE("another process's lock is refused, naming the path and the process") {
  TempDir dir("lock");
  const std::string path = (dir.path / "run.h5").string();
  { std::ofstream(path) << "the first run's data"; }
  const pid_t pid = holder(path);
  std::string message;
  try {
    FileLock second(path);
  } catch (const lpm::Error& e) {
    message = e.what();
  }
  CHECK(message.find("'" + path + "' is being written by another run") != std::string::npos);
  CHECK(message.find("(process " + std::to_string(pid) + ")") != std::string::npos);
  // The refused writer touched nothing: the first run's file is as it was.
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(text == "the first run's data");
  // kill -9 drops the lock with the process; the stale sidecar is taken over.
  lpm::test::kill_child(pid);
  CHECK(fs::exists(path + ".lock"));
  FileLock after(path);
  CHECK(after.locked());
}

TEST_CASE("a second writer in the same process is refused; release removes the sidecar") {
  TempDir dir("lock");
  const std::string path = (dir.path / "run.h5").string();
  {
    FileLock first(path);
    CHECK(fs::exists(path + ".lock"));
    CHECK_THROWS_WITH_AS(FileLock{path}, doctest::Contains("already being written by this process"),
                         lpm::Error);
    FileLock moved(std::move(first));
    CHECK(moved.locked());
    CHECK_FALSE(first.locked());
  }
  CHECK_FALSE(fs::exists(path + ".lock"));
  FileLock again(path);  // free again
  CHECK(again.locked());
  // An unwritable place is an error naming the lock file.
  CHECK_THROWS_WITH_AS(FileLock{"/proc/no/such/dir/run.h5"}, doctest::Contains("lock file"),
                       lpm::Error);
}

}
