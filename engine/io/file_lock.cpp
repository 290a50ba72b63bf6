#include "engine/io/file_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

#include "engine/core/types.hpp"

namespace lpm {

namespace {

std::string read_owner(int fd) {
  char buf[32] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string pid(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
  while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
  return pid;
}

bool same_file(int fd, const std::string& path) {
  struct stat a {}, b {};
  return ::fstat(fd, &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
         a.st_ino == b.st_ino;
}

}  // namespace

FileLock::FileLock(const std::string& path) : lock_path_(path + ".lock") {
  // A device or pipe (/dev/full, /dev/null) is no run file that two runs could mix.
  struct stat target {};
  if (::stat(path.c_str(), &target) == 0 && !S_ISREG(target.st_mode)) return;
  // Retry while the sidecar is replaced under us: a holder releasing it unlinks it, and a
  // lock on the unlinked inode would protect nothing.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0)
      throw Error(detail::concat("output file '", path, "': cannot create its lock file '",
                                 lock_path_, "': ", std::strerror(errno)));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      const std::string owner = read_owner(fd);
      ::close(fd);
      if (e == EWOULDBLOCK && owner == std::to_string(::getpid()))
        throw Error(detail::concat("output file '", path,
                                   "' is already being written by this process (another output "
                                   "of this script, or a simulation still alive): give each "
                                   "output its own file"));
      if (e == EWOULDBLOCK)
        throw Error(detail::concat(
            "output file '", path, "' is being written by another run",
            owner.empty() ? std::string() : " (process " + owner + ")",
            ": two runs on one file would mix their frames. Give this run another out=, or "
            "wait for that one to finish"));
      throw Error(detail::concat("output file '", path, "': cannot lock '", lock_path_, "': ",
                                 std::strerror(e)));
    }
    if (!same_file(fd, lock_path_)) {  // released and unlinked meanwhile: take the new one
      ::close(fd);
      continue;
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) < 0) {
      // The lock holds without the id; only the message of a second run would lack it.
    }
    fd_ = fd;
    return;
  }
  throw Error(detail::concat("output file '", path, "': its lock file '", lock_path_,
                             "' keeps being replaced"));
}

void FileLock::release() noexcept {
  if (fd_ < 0) return;
  ::unlink(lock_path_.c_str());  // while still holding the lock (see the constructor)
  ::close(fd_);
  fd_ = -1;
}

FileLock::~FileLock() { release(); }

FileLock::FileLock(FileLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), lock_path_(std::move(other.lock_path_)) {}

FileLock& FileLock::operator=(FileLock&& other) noexcept {
  if (this != &other) {
    release();
    fd_ = std::exchange(other.fd_, -1);
    lock_path_ = std::move(other.lock_path_);
  }
  return *this;
}

}  // namespace lpm
