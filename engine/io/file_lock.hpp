// An exclusive lock on an output file for the length of a run, so that a second run on
// the same path fails at once instead of mixing its frames into the first one's file
// (docs/output.md, "One run per file"). The lock is flock() on a sidecar `<path>.lock`
// beside the resolved path (output_paths.hpp: a symlink or '..' reaches the same lock),
// holding the owner's process id and what it writes there, not on the file itself: HDF5
// opens and closes the file itself (a record lock would drop with any close), and readers
// (h5py, ParaView) keep reading a file that is being written. The kernel drops the lock
// when the process dies, kill -9 included (the stale sidecar is then simply taken over); a
// clean release removes the sidecar. A second writer inside the same process is refused too.
#pragma once
#include <string>

namespace lpm {

class FileLock {
 public:
  FileLock() = default;
  // Locks path (through its sidecar) for `use` (in messages: "output file", "checkpoint"),
  // recording it for other runs' messages as `held_as` ("output file 'run.h5'"). Throws
  // lpm::Error naming the path, the owning process and its use when another writer holds it.
  // A path that is not a regular file (a device such as /dev/full) is not locked; neither is
  // one whose lock file cannot be made when `optional` (the writer's own error follows).
  explicit FileLock(const std::string& path, const std::string& use = "output file",
                    const std::string& held_as = "", bool optional = false);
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

// The refusal of a second writer of one use inside this process (FileLock, output_paths).
std::string written_by_this_process(const std::string& use, const std::string& path);

}  // namespace lpm
