// The one rule for every file a run writes (docs/output.md, "Names that cannot collide"):
// before a writer opens a path, the path is resolved (symlinks and '..' followed; an
// existing file also by device and inode, so a hard link is the same file) and refused when
// it is
//   - a file this process claimed: its run files (output file, XDMF sidecar, their locks and
//     temporary files), a checkpoint_every checkpoint, or the case script being run;
//   - a file another lpm run holds (through its lock, file_lock.hpp, which every claimed
//     file and every one-off write takes beside the resolved path);
//   - anything but a regular file or nothing: a directory, device, FIFO or socket. A
//     temporary file renamed over its target checks the target again just before.
// The messages name the path and both uses ("cannot write snapshot 'out.h5': it is this
// run's output file"). Writers call this themselves (output_hdf5, xdmf, checkpoint,
// snapshot, matrix_io), so no front end can forget it.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "engine/io/file_lock.hpp"

namespace lpm {

// The path a writer would reach: absolute, symlinks and '..' resolved (a dangling symlink
// as the last component is followed to the file its writer would create).
std::string resolve_output_path(const std::string& path);
// The file a write to `path` replaces when it renames a new file over it: `path` itself, or,
// when it is a symbolic link, the end of its chain of links (dangling too), so that the link
// is written through instead of replaced. Relative where `path` and the links are: a
// checkpoint's temporary name, built from it, is then what every process would resolve in
// its own working directory. Throws lpm::Error when the links do not end (a loop).
std::string replaced_file(const std::string& path);

// A file of this run for as long as the claim lives: other writers of this process are
// refused on it, and with a lock, other lpm runs too.
class PathClaim {
 public:
  PathClaim() = default;
  ~PathClaim();
  PathClaim(PathClaim&& other) noexcept;
  PathClaim& operator=(PathClaim&& other) noexcept;
  PathClaim(const PathClaim&) = delete;
  PathClaim& operator=(const PathClaim&) = delete;

  bool held() const { return !entries_.empty(); }
  const std::string& path() const { return path_; }
  // Whether path resolves to the claimed file.
  bool covers(const std::string& path) const;

 private:
  friend PathClaim claim_output_path(const std::string&, const std::string&, const std::string&,
                                     bool);
  friend PathClaim protect_input_path(const std::string&, const std::string&);
  friend void check_output_path(const std::string&, const std::string&, const std::string&,
                                const PathClaim*);
  void release() noexcept;
  std::string path_;
  std::vector<std::uint64_t> entries_;  // in the registry: the file, and its lock file
  FileLock lock_;
};

// Throws lpm::Error "cannot write <use> '<path>'<of>: it is ..." when path is, or resolves
// to, a file this process claimed (but those of `except`), or exists and is not a regular
// file. A path whose directory is missing passes: the writer reports that in its own words.
void check_output_path(const std::string& path, const std::string& use, const std::string& of = "",
                       const PathClaim* except = nullptr);

// The part of check_output_path that a rename repeats just before it replaces path.
void check_regular_or_absent(const std::string& path, const std::string& use,
                             const std::string& of = "");

// check_output_path, then claims path as this run's `use` `of` ("output file", "XDMF
// sidecar of output file 'run.h5'", "checkpoint"), and with `lock` its lock file too, which
// other runs see.
PathClaim claim_output_path(const std::string& path, const std::string& use,
                            const std::string& of = "", bool lock = true);

// A file the run reads and must not write (the case script): described as `as`.
PathClaim protect_input_path(const std::string& path, const std::string& as);

// A one-off write (a snapshot, sim:checkpoint(file), an operator export): check_output_path,
// and the other runs' lock for as long as the returned lock lives (none when the directory
// cannot hold one: the writer then fails on its own). When `held` is path's claim, the write
// goes under it: its own files pass and it holds the lock already.
FileLock lock_for_write(const std::string& path, const std::string& use,
                        const PathClaim* held = nullptr);

}  // namespace lpm
