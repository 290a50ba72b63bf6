#include "engine/io/output_paths.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <mutex>
#include <utility>

#include "engine/core/types.hpp"

namespace lpm {

namespace {

namespace fs = std::filesystem;

// A file this process claimed: its resolved path (compared as text, and by device and
// inode once it exists) and what it is, for the message of a writer that collides with it.
struct Entry {
  std::uint64_t id = 0;
  std::string resolved, path;
  std::string as;   // "this run's output file", "the case script being run"
  std::string use;  // a claim's plain use ("output file"): a second one gets file_lock's words
};

struct Registry {
  std::mutex mutex;
  std::vector<Entry> entries;
  std::uint64_t next_id = 1;
};

Registry& registry() {
  static Registry r;
  return r;
}

std::uint64_t add_entry(Entry e) {
  Registry& r = registry();
  const std::lock_guard guard(r.mutex);
  e.id = r.next_id++;
  r.entries.push_back(std::move(e));
  return r.entries.back().id;
}

bool same_file(const std::string& resolved, const struct stat* st, const Entry& e) {
  if (resolved == e.resolved) return true;
  struct stat other {};
  return st && ::stat(e.resolved.c_str(), &other) == 0 && other.st_dev == st->st_dev &&
         other.st_ino == st->st_ino;
}

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

std::string subject(const std::string& path, const std::string& use, const std::string& of) {
  return detail::concat("cannot write ", use, " '", path, "'", of.empty() ? "" : " " + of);
}

}  // namespace

std::string resolve_output_path(const std::string& path) {
  fs::path p = path;
  std::error_code ec;
  // A dangling symlink: its writer would create the file it points to.
  for (int hops = 0; hops < 40; ++hops) {
    struct stat l {};
    struct stat s {};
    if (::lstat(p.c_str(), &l) != 0 || !S_ISLNK(l.st_mode) || ::stat(p.c_str(), &s) == 0) break;
    const fs::path target = fs::read_symlink(p, ec);
    if (ec) break;
    p = target.is_absolute() ? target : p.parent_path() / target;
  }
  const fs::path absolute = fs::absolute(p, ec);
  if (ec) return p.lexically_normal().string();
  const fs::path canonical = fs::weakly_canonical(absolute, ec);
  return ec ? absolute.lexically_normal().string() : canonical.string();
}

std::string replaced_file(const std::string& path) {
  fs::path p = path;
  std::error_code ec;
  for (int hops = 0; hops < 40; ++hops) {
    struct stat l {};
    if (::lstat(p.c_str(), &l) != 0 || !S_ISLNK(l.st_mode)) return p.string();
    const fs::path target = fs::read_symlink(p, ec);
    if (ec) return p.string();
    p = target.is_absolute() ? target : p.parent_path() / target;
  }
  // Still a link (a loop, or a chain longer than the kernel follows): a rename onto it would
  // replace a link, and stat() of it fails, so nothing else would refuse it.
  struct stat l {};
  if (::lstat(p.c_str(), &l) == 0 && S_ISLNK(l.st_mode))
    throw Error(detail::concat("cannot write '", path,
                               "': its symbolic links do not end in a file (a loop, or more "
                               "than 40 of them): give it another file name"));
  return p.string();
}

void check_regular_or_absent(const std::string& path, const std::string& use,
                             const std::string& of) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw Error(detail::concat(subject(path, use, of), ": it is ", kind_of(st.st_mode),
                               ", not a regular file (lpm writes regular files only: give a "
                               "file name)"));
}

void check_output_path(const std::string& path, const std::string& use, const std::string& of,
                       const PathClaim* except) {
  LPM_REQUIRE(!path.empty(), use, " path is empty");
  check_regular_or_absent(path, use, of);
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  const std::string resolved = resolve_output_path(path);
  Registry& r = registry();
  const std::lock_guard guard(r.mutex);
  for (const Entry& e : r.entries) {
    if (except &&
        std::find(except->entries_.begin(), except->entries_.end(), e.id) != except->entries_.end())
      continue;
    if (!same_file(resolved, exists ? &st : nullptr, e)) continue;
    if (!e.use.empty() && e.use == use && of.empty())  // two of a kind: file_lock's words
      throw Error(written_by_this_process(use, path));
    throw Error(
        detail::concat(subject(path, use, of), ": it is ",
                       e.path == path ? e.as : "the same file as " + e.as + ", '" + e.path + "'",
                       ": give it another file name"));
  }
}

PathClaim claim_output_path(const std::string& path, const std::string& use, const std::string& of,
                            bool lock) {
  check_output_path(path, use, of);
  PathClaim claim;
  claim.path_ = path;
  const std::string resolved = resolve_output_path(path);
  const std::string what = use + (of.empty() ? "" : " " + of);
  claim.entries_.push_back(
      add_entry({0, resolved, path, "this run's " + what, of.empty() ? use : ""}));
  if (lock) {
    // Claimed too, so that no writer of this process takes the lock file for its own (nor
    // the lock for one of this run's files).
    check_output_path(resolved + ".lock", "lock file", "of this run's " + what + " '" + path + "'");
    claim.entries_.push_back(add_entry(
        {0, resolved + ".lock", path + ".lock", "the lock file of this run's " + what, ""}));
    claim.lock_ = FileLock(path, use, use + " '" + resolved + "'" + (of.empty() ? "" : " " + of));
  }
  return claim;
}

PathClaim protect_input_path(const std::string& path, const std::string& as) {
  PathClaim claim;
  claim.path_ = path;
  claim.entries_.push_back(add_entry({0, resolve_output_path(path), path, as, ""}));
  return claim;
}

FileLock lock_for_write(const std::string& path, const std::string& use, const PathClaim* held) {
  const bool under_claim = held && held->held() && held->covers(path);
  check_output_path(path, use, "", under_claim ? held : nullptr);
  if (under_claim) return FileLock();
  return FileLock(path, use, use + " '" + resolve_output_path(path) + "'", true);
}

bool PathClaim::covers(const std::string& path) const {
  if (entries_.empty()) return false;
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  Registry& r = registry();
  const std::lock_guard guard(r.mutex);
  for (const Entry& e : r.entries)
    if (e.id == entries_.front())
      return same_file(resolve_output_path(path), exists ? &st : nullptr, e);
  return false;
}

void PathClaim::release() noexcept {
  lock_ = FileLock();
  if (entries_.empty()) return;
  Registry& r = registry();
  const std::lock_guard guard(r.mutex);
  std::erase_if(r.entries, [&](const Entry& e) {
    return std::find(entries_.begin(), entries_.end(), e.id) != entries_.end();
  });
  entries_.clear();
}

PathClaim::~PathClaim() { release(); }

PathClaim::PathClaim(PathClaim&& other) noexcept
    : path_(std::move(other.path_)),
      entries_(std::move(other.entries_)),
      lock_(std::move(other.lock_)) {
  other.entries_.clear();
}

PathClaim& PathClaim::operator=(PathClaim&& other) noexcept {
  if (this != &other) {
    release();
    path_ = std::move(other.path_);
    entries_ = std::move(other.entries_);
    other.entries_.clear();
    lock_ = std::move(other.lock_);
  }
  return *this;
}

}  // namespace lpm
