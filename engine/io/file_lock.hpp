// An exclusive lock on an output file for the length of a run, so that a second run on
// the same path fails at once instead of mixing its frames into the first one's file
// (docs/output.md, "One run per file"). The lock is flock() on a sidecar `<path>.lock`
// holding the owner's process id, not on the HDF5 file: HDF5 opens and closes the file
// itself (a record lock would drop with any close), and readers (h5py, ParaView) keep
// reading a file that is being written. The kernel drops the lock when the process dies,
// kill -9 included (the stale sidecar is then simply taken over); a clean release removes
// the sidecar. A second writer inside the same process is refused too.
#pragma once
#include <string>

namespace lpm {

class FileLock {
 public:
  FileLock() = default;
  // Locks path (through its sidecar). Throws lpm::Error naming the path and the owning
  // process when another writer holds it. A path that is not a regular file (a device such
  // as /dev/full) is not locked.
  explicit FileLock(const std::string& path);
  ~FileLock();
  FileLock(FileLock&& other) noexcept;
  FileLock& operator=(FileLock&& other) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

  bool locked() const { return fd_ >= 0; }

 private:
  void release() noexcept;
  int fd_ = -1;
  std::string lock_path_;
};

}  // namespace lpm
