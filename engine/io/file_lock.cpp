#include "engine/io/file_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

#include "engine/core/types.hpp"
#include "engine/io/output_paths.hpp"

namespace lpm {

namespace {

// The holder's process id (first line) and what it writes there (second line).
std::pair<std::string, std::string> read_owner(int fd) {
  char buf[512] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  const std::string text(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
  const auto line = [&](std::size_t from) {
    const std::size_t end = std::min(text.find('\n', from), text.size());
    std::string s = from < text.size() ? text.substr(from, end - from) : std::string();
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return std::pair{s, end + 1};
  };
  const auto [pid, next] = line(0);
  return {pid, line(next).first};
}

bool same_file(int fd, const std::string& path) {
  struct stat a {}, b {};
  return ::fstat(fd, &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
         a.st_ino == b.st_ino;
}

}  // namespace

std::string written_by_this_process(const std::string& use, const std::string& path) {
  return detail::concat(use, " '", path,
                        "' is already being written by this process (another output of this "
                        "script, or a simulation still alive): give each output its own file");
}

FileLock::FileLock(const std::string& path, const std::string& use, const std::string& held_as,
                   bool optional)
    : lock_path_(resolve_output_path(path) + ".lock") {
  // A device or pipe (/dev/full, /dev/null) is no run file that two runs could mix.
  struct stat target {};
  if (::stat(path.c_str(), &target) == 0 && !S_ISREG(target.st_mode)) return;
  // Retry while the sidecar is replaced under us: a holder releasing it unlinks it, and a
  // lock on the unlinked inode would protect nothing.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0 && optional) return;
    if (fd < 0)
      throw Error(detail::concat(use, " '", path, "': cannot create its lock file '", lock_path_,
                                 "': ", std::strerror(errno)));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      const auto [owner, owner_use] = read_owner(fd);
      ::close(fd);
      if (e == EWOULDBLOCK && owner == std::to_string(::getpid()))
        throw Error(written_by_this_process(use, path));
      if (e == EWOULDBLOCK)
        throw Error(detail::concat(
            use, " '", path, "' is being written by another run",
            owner.empty() ? std::string() : " (process " + owner + ")",
            owner_use.empty() ? std::string() : ", as its " + owner_use,
            ": two runs on one file would mix their data. Give this run another file name "
            "(out=), or wait for that one to finish"));
      throw Error(
          detail::concat(use, " '", path, "': cannot lock '", lock_path_, "': ", std::strerror(e)));
    }
    if (!same_file(fd, lock_path_)) {  // released and unlinked meanwhile: take the new one
      ::close(fd);
      continue;
    }
    const std::string pid = std::to_string(::getpid()) + "\n" +
                            (held_as.empty() ? use + " '" + path + "'" : held_as) + "\n";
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
