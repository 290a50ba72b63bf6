#include "engine/io/checkpoint.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "engine/io/hdf5.hpp"
#include "engine/io/output_paths.hpp"
#include "engine/io/root_work.hpp"

#ifdef LPM_HDF5_PARALLEL
#include <mpi.h>
#endif

namespace lpm {

namespace {
constexpr std::int64_t kFormatVersion =
    2;  // 2: the fingerprint is the whole body's, whatever its parts

std::string where_of(const std::string& path) { return "checkpoint '" + path + "'"; }

void write_vector(hid_t group, const char* name, const double* data, Index rows, int cols,
                  const std::string& where) {
  h5::write_matrix(group, name, data, rows, cols, where);
}

// fsync of a closed file by path: the data reach the disk before the rename publishes them.
void sync_file(const std::string& path, const std::string& where) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0 || ::fsync(fd) != 0) {
    const int reason = errno;
    if (fd >= 0) ::close(fd);
    throw Error(detail::concat(where, ": cannot sync the file: ", std::strerror(reason)));
  }
  ::close(fd);
}

// The particle fields of /state, each N x cols (1D when cols = 1): written whole here, or,
// for a collective write, created with their place in the file fixed at once and nothing
// filled, so that every process's rows are raw data written later without touching the
// file's metadata (reserve() then gives the place disk blocks).
void field(hid_t group, const char* name, const double* data, Index rows, int cols, bool later,
           const std::string& where) {
  if (!later) return h5::write_matrix(group, name, data, rows, cols, where);
  using namespace h5;
  const std::string what = std::string("cannot create dataset '") + name + "'";
  const hsize_t dims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
  Handle space = checked(H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose, where, what);
  Handle dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, where, what);
  check(H5Pset_alloc_time(dcpl.get(), H5D_ALLOC_TIME_EARLY), where, what);
  check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), where, what);
  checked(
      H5Dcreate2(group, name, H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
      H5Dclose, where, what);
}

// A file whose datasets were allocated without a fill is sparse: its blocks are given now, on
// rank 0, so that a full disk fails here, on rank 0, before any process writes its rows,
// and not in the collective writes on some processes only.
void reserve(const std::string& path, const std::string& where) {
  const int fd = ::open(path.c_str(), O_RDWR);
  struct stat st {};
  int reason = fd < 0 ? errno : 0;
  if (fd >= 0) {
    if (::fstat(fd, &st) != 0)
      reason = errno;
    else
      reason = ::posix_fallocate(fd, 0, st.st_size);  // returns the error number
    ::close(fd);
  }
  if (reason != 0)
    throw Error(
        detail::concat(where, ": cannot reserve the file's space: ", std::strerror(reason)));
}

// Everything of the file; with fields_later, the particle fields' datasets are left for
// write_rows (the state then holds one process's rows of state.particles).
void write_file(const std::string& tmp, const Checkpoint& c, const std::string& where,
                bool fields_later) {
  using namespace h5;
  const SimulationState& s = c.state;
  LPM_REQUIRE(fields_later || (s.rows_begin == 0 && (s.particles < 0 || s.particles == s.D.size())),
              where, ": a checkpoint of part of a body is written by all its processes together");
  Handle file = checked(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose,
                        where, "cannot create the file");
  const hid_t root = file.get();
  write_attribute(root, "format", std::string("lpm-checkpoint"), where);
  write_attribute(root, "format_version", kFormatVersion, where);
  write_attribute(root, "version", std::string(LPM_VERSION), where);
  write_attribute(root, "step", std::int64_t{s.step}, where);
  write_attribute(root, "time", c.time, where);
  write_attribute(root, "dt", c.dt, where);
  write_attribute(root, "dim", std::int64_t{c.dim}, where);
  {
    Handle g = create_group(root, "state", where);
    const Index N = fields_later ? s.particles : s.D.size();
    field(g.get(), "u", s.u.data(), N, c.dim, fields_later, where);
    field(g.get(), "v", s.v.data(), N, c.dim, fields_later, where);
    field(g.get(), "damage", s.D.data(), N, 1, fields_later, where);
    field(g.get(), "stress_history", s.sigma_t.data(), N, 1, fields_later, where);
    field(g.get(), "crack_normal", s.crack_normal.data(), N, c.dim, fields_later, where);
    if (s.branch.size())  // a criterion with a compressive-shear branch only
      field(g.get(), "damage_branch", s.branch.data(), N, 1, fields_later, where);
    write_vector(g.get(), "boundary", s.boundary.data(), Index(s.boundary.size()), 1, where);
    write_attribute(g.get(), "external_work", s.external_work, where);
    Handle t = create_group(g.get(), "trackers", where);
    write_attribute(t.get(), "count", std::int64_t(s.trackers.size()), where);
    for (std::size_t k = 0; k < s.trackers.size(); ++k)
      write_vector(t.get(), std::to_string(k).c_str(), s.trackers[k].data(),
                   Index(s.trackers[k].size()), 1, where);
  }
  {
    Handle g = create_group(root, "fingerprint", where);
    for (const auto& p : c.fingerprint) {
      std::int64_t bits;
      std::memcpy(&bits, &p.hash, sizeof bits);
      write_attribute(g.get(), p.name, bits, where);
      write_attribute(g.get(), p.name + "_about", p.description, where);
    }
    write_attribute(g.get(), "parts", std::int64_t(c.fingerprint.size()), where);
    for (std::size_t i = 0; i < c.fingerprint.size(); ++i)
      write_attribute(g.get(), "part_" + std::to_string(i), c.fingerprint[i].name, where);
  }
  {
    Handle g = create_group(root, "extra", where);
    for (const auto& [k, v] : c.numbers) write_attribute(g.get(), k, v, where);
    for (const auto& [k, v] : c.text) write_attribute(g.get(), k, v, where);
  }
  check(H5Fflush(root, H5F_SCOPE_GLOBAL), where, "cannot flush");
  check(file.close(), where, "cannot close the file");
  if (fields_later) reserve(tmp, where);
}

#ifdef LPM_HDF5_PARALLEL
// Before anything collective touches the file: every process's rows are rows of the body,
// and together they are as many as its particles (they are disjoint: each process's owned).
void check_rows(const Checkpoint& c, const void* comm, const std::string& where) {
  const SimulationState& s = c.state;
  const Index first = s.rows_begin, count = s.D.size();
  on_every_process_of(comm, [&] {
    LPM_REQUIRE(s.particles >= 0 && first >= 0 && first + count <= s.particles &&
                    s.u.size() == count * c.dim && s.v.size() == count * c.dim &&
                    s.sigma_t.size() == count && s.crack_normal.size() == count * c.dim,
                where, ": this process's rows [", first, ", ", first + count, ") are not rows of ",
                s.particles, " particles");
  });
  long long total = count;
  MPI_Allreduce(MPI_IN_PLACE, &total, 1, MPI_LONG_LONG, MPI_SUM,
                *static_cast<const MPI_Comm*>(comm));
  LPM_REQUIRE(total == s.particles, where, ": the processes hold ", total, " rows of ", s.particles,
              " particles");
}

// Every process's rows of the fields write_file left, through MPI-IO, collectively. No
// process leaves between the collective calls (opening, each dataset's write, closing):
// one that fails goes on with the others and reports its first error at the end, so that
// on_every_process_of can make it every process's. (A failure inside HDF5's own collective
// steps on some processes only would still hang; the rows were checked, the file's space
// reserved and its presence agreed before, so what is left is an I/O error of the system.)
void write_rows(const std::string& tmp, const Checkpoint& c, MPI_Comm comm,
                const std::string& where) {
  using namespace h5;
  const SimulationState& s = c.state;
  const Index first = s.rows_begin, count = s.D.size();
  std::string error;
  const auto note = [&](herr_t status, const std::string& what) {
    if (status >= 0) return true;
    if (error.empty()) error = detail::concat(where, ": ", what, ": ", reason());
    return false;
  };
  const auto id = [&](hid_t h, const std::string& what) {
    note(h >= 0 ? 0 : -1, what);
    return h;
  };
  Handle fapl(id(H5Pcreate(H5P_FILE_ACCESS), "cannot open the file for MPI-IO"), H5Pclose);
  note(H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL), "cannot open the file for MPI-IO");
  Handle dxpl(id(H5Pcreate(H5P_DATASET_XFER), "cannot set up collective writes"), H5Pclose);
  note(H5Pset_dxpl_mpio(dxpl.get(), H5FD_MPIO_COLLECTIVE), "cannot set up collective writes");
  Handle file(id(H5Fopen(tmp.c_str(), H5F_ACC_RDWR, fapl.get()), "cannot open the file for MPI-IO"),
              H5Fclose);
  if (file.get() < 0) throw Error(error);  // (collective: it failed everywhere, or HDF5 hangs)
  {
    Handle g(id(H5Gopen2(file.get(), "state", H5P_DEFAULT), "no group state"), H5Gclose);
    const auto rows = [&](const char* name, const double* data, int cols) {
      const std::string what = std::string("cannot write dataset '") + name + "'";
      Handle set(id(H5Dopen2(g.get(), name, H5P_DEFAULT), what), H5Dclose);
      Handle space(id(H5Dget_space(set.get()), what), H5Sclose);
      const hsize_t start[2] = {static_cast<hsize_t>(first), 0},
                    size[2] = {static_cast<hsize_t>(count), static_cast<hsize_t>(cols)};
      Handle mem(id(H5Screate_simple(cols == 1 ? 1 : 2, size, nullptr), what), H5Sclose);
      if (count > 0) {
        note(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, size, nullptr), what);
      } else {
        note(H5Sselect_none(space.get()), what);
        note(H5Sselect_none(mem.get()), what);
      }
      note(H5Dwrite(set.get(), H5T_NATIVE_DOUBLE, mem.get(), space.get(), dxpl.get(), data), what);
    };
    rows("u", s.u.data(), c.dim);
    rows("v", s.v.data(), c.dim);
    rows("damage", s.D.data(), 1);
    rows("stress_history", s.sigma_t.data(), 1);
    rows("crack_normal", s.crack_normal.data(), c.dim);
    if (s.branch.size()) rows("damage_branch", s.branch.data(), 1);
  }
  note(file.close(), "cannot close the file");  // collective; it writes what is cached
  if (!error.empty()) throw Error(error);
}
#endif

// Publishes tmp as path: synced, then renamed over it; tmp is gone either way. The rename
// never replaces what is not a regular file (output_paths.hpp), even one put there while the
// checkpoint was written.
void publish(const std::string& tmp, const std::string& path, const std::string& where) {
  try {
    sync_file(tmp, where);
    check_regular_or_absent(path, "checkpoint");
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int reason = errno;
    ::unlink(tmp.c_str());
    throw Error(detail::concat(
        where, ": cannot rename the new checkpoint over it: ", std::strerror(reason)));
  }
}

herr_t collect_attribute(hid_t, const char* name, const H5A_info_t*, void* out) {
  static_cast<std::vector<std::string>*>(out)->emplace_back(name);
  return 0;
}

Vec to_vec(const std::vector<double>& x) { return Eigen::Map<const Vec>(x.data(), Index(x.size())); }

// Why path is not a file to read a checkpoint from ("" when it is a regular file).
std::string not_a_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  switch (st.type()) {
    case fs::file_type::regular:
      return "";
    case fs::file_type::not_found:
      return "no such file";
    case fs::file_type::directory:
      return "it is a directory, not a checkpoint file";
    case fs::file_type::character:
    case fs::file_type::block:
      return "it is a device, not a checkpoint file";
    case fs::file_type::fifo:
      return "it is a FIFO, not a checkpoint file";
    case fs::file_type::socket:
      return "it is a socket, not a checkpoint file";
    default:
      return ec ? "cannot look at it: " + ec.message() : "not a regular file";
  }
}

// The state a run can hold, or the dataset and entry that is not (a damaged or edited
// file): u and v finite, D in [0, 1], the Rankine history sigma_t >= 0 (a maximum of
// <sigma_1> from 0, Eq. 5), +inf only where D = 1 (sim:set's inverse of Eq. 5 at D = 1).
// Particles are numbered from 1 in the whole body's order (the rows start at first).
void check_values(const SimulationState& s, int dim, Index first, const std::string& where) {
  const auto bad = [&](const std::string& set, const std::string& at, double value,
                       const char* rule) {
    throw Error(detail::concat(where, ": ", set, " holds ", value, " at ", at, " (", rule,
                               "): the file is damaged or was edited; it is not restored"));
  };
  const auto particle = [&](Index row) { return "particle " + std::to_string(first + row + 1); };
  for (Index i = 0; i < s.u.size(); ++i)
    if (!std::isfinite(s.u[i]))
      bad("dataset /state/u", particle(i / dim), s.u[i], "finite expected");
  for (Index i = 0; i < s.v.size(); ++i)
    if (!std::isfinite(s.v[i]))
      bad("dataset /state/v", particle(i / dim), s.v[i], "finite expected");
  for (Index i = 0; i < s.D.size(); ++i)
    if (!(s.D[i] >= 0.0 && s.D[i] <= 1.0))
      bad("dataset /state/damage", particle(i), s.D[i], "damage lies in [0, 1]");
  for (Index i = 0; i < s.sigma_t.size(); ++i) {
    const double h = s.sigma_t[i];
    if (!(h >= 0.0) || (std::isinf(h) && s.D[i] != 1.0))
      bad("dataset /state/stress_history", particle(i), h,
          "the history of Eq. 5 is >= 0, and infinite only where D = 1");
  }
  for (std::size_t i = 0; i < s.boundary.size(); ++i)
    if (!std::isfinite(s.boundary[i]))
      bad("dataset /state/boundary", "entry " + std::to_string(i + 1), s.boundary[i],
          "finite expected");
  if (!std::isfinite(s.external_work))
    bad("attribute external_work of /state", "its value", s.external_work, "finite expected");
}
}  // namespace

Checkpoint make_checkpoint(const Simulation& sim) {
  Checkpoint c;
  c.state = sim.state();
  c.time = sim.time();
  c.dt = sim.dt();
  c.dim = sim.dim();
  c.fingerprint = sim.fingerprint(sim.time());
  return c;
}

void write_checkpoint(const std::string& path, const Checkpoint& c,
                      const CheckpointWriters& writers, const PathClaim* held) {
  LPM_REQUIRE(!path.empty(), "checkpoint path is empty");
  const std::string where = where_of(path);
  h5::ErrorSilencer silencer;
  const bool together = writers.comm != nullptr;
#ifdef LPM_HDF5_PARALLEL
  if (together) check_rows(c, writers.comm, where);
#else
  if (together)
    throw Error(where +
                ": a distributed run's checkpoint needs an HDF5 built for MPI "
                "(build with -DLPM_WITH_MPI=ON)");
#endif
  // Beside the target (a rename within one file system is atomic), unique to rank 0's process.
  // The target is the end of its links (replaced_file): a symbolic link is written through,
  // never replaced.
  const std::string target = replaced_file(path);
  std::string tmp = target + ".tmp" + std::to_string(::getpid());
  FileLock lock;  // until the rename: another run's files, or this run's, are refused first
  on_root_of(writers.comm, writers.root, [&] {
    lock = lock_for_write(path, "checkpoint", held);
    check_output_path(tmp, "checkpoint", "(its temporary file)");
    try {
      write_file(tmp, c, where, together);
      if (!together) publish(tmp, target, where);
    } catch (...) {
      ::unlink(tmp.c_str());
      throw;
    }
  });
  if (!together) return;
#ifdef LPM_HDF5_PARALLEL
  const MPI_Comm comm = *static_cast<const MPI_Comm*>(writers.comm);
  int length = static_cast<int>(tmp.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, comm);
  tmp.resize(static_cast<std::size_t>(length));
  MPI_Bcast(tmp.data(), length, MPI_CHAR, 0, comm);
  try {
    // A directory that some processes do not see (not shared between the machines) fails
    // here on all, before the collective open.
    on_every_process_of(writers.comm, [&] {
      if (::access(tmp.c_str(), W_OK) == 0) return;
      const int reason = errno;
      int rank = 0;
      MPI_Comm_rank(comm, &rank);
      throw Error(detail::concat(where, ": process ", rank, " cannot write '", tmp,
                                 "' that rank 0 made: ", std::strerror(reason),
                                 " (every process must see the checkpoint's directory)"));
    });
    on_every_process_of(writers.comm, [&] { write_rows(tmp, c, comm, where); });
  } catch (...) {
    if (writers.root) ::unlink(tmp.c_str());
    throw;
  }
  on_root_of(writers.comm, writers.root, [&] { publish(tmp, target, where); });
#endif
}

Checkpoint read_checkpoint(const std::string& path, const CheckpointRows* rows) {
  const std::string where = where_of(path);
  if (const std::string why = not_a_file(path); !why.empty()) throw Error(where + ": " + why);
  using namespace h5;
  ErrorSilencer silencer;
  Handle file = checked(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, where,
                        "cannot open the file");
  const hid_t root = file.get();
  if (!has_attribute(root, "format", where) || read_string(root, "format", where) != "lpm-checkpoint")
    throw Error(where + ": not an lpm checkpoint (no format = \"lpm-checkpoint\")");
  const std::int64_t version = read_int(root, "format_version", where);
  if (version != kFormatVersion)
    throw Error(detail::concat(where, ": format version ", version, ", this lpm reads ",
                               kFormatVersion));
  Checkpoint c;
  c.time = read_double(root, "time", where);
  c.dt = read_double(root, "dt", where);
  c.dim = static_cast<int>(read_int(root, "dim", where));
  SimulationState& s = c.state;
  s.step = read_int(root, "step", where);
  {
    Handle g = open_group(root, "state", where);
    if (rows) {
      Index n = 0;
      s.u = to_vec(read_rows(g.get(), "u", rows->first, rows->count, n, where));
      s.v = to_vec(read_rows(g.get(), "v", rows->first, rows->count, n, where));
      s.D = to_vec(read_rows(g.get(), "damage", rows->first, rows->count, n, where)).array();
      s.sigma_t =
          to_vec(read_rows(g.get(), "stress_history", rows->first, rows->count, n, where)).array();
      if (has_link(g.get(), "crack_normal", where))
        s.crack_normal = to_vec(read_rows(g.get(), "crack_normal", rows->first, rows->count, n, where));
      if (has_link(g.get(), "damage_branch", where))
        s.branch = to_vec(read_rows(g.get(), "damage_branch", rows->first, rows->count, n, where));
      s.rows_begin = rows->first;
      s.particles = n;
    } else {
      s.u = to_vec(read_doubles(g.get(), "u", where));
      s.v = to_vec(read_doubles(g.get(), "v", where));
      s.D = to_vec(read_doubles(g.get(), "damage", where)).array();
      s.sigma_t = to_vec(read_doubles(g.get(), "stress_history", where)).array();
      if (has_link(g.get(), "crack_normal", where))
        s.crack_normal = to_vec(read_doubles(g.get(), "crack_normal", where));
      if (has_link(g.get(), "damage_branch", where))
        s.branch = to_vec(read_doubles(g.get(), "damage_branch", where));
    }
    s.boundary = read_doubles(g.get(), "boundary", where);
    s.external_work = read_double(g.get(), "external_work", where);
    Handle t = open_group(g.get(), "trackers", where);
    const std::int64_t count = read_int(t.get(), "count", where);
    for (std::int64_t k = 0; k < count; ++k)
      s.trackers.push_back(read_doubles(t.get(), std::to_string(k), where));
    LPM_REQUIRE(s.u.size() == s.D.size() * c.dim && s.v.size() == s.u.size() &&
                    s.sigma_t.size() == s.D.size(),
                where, ": the datasets of /state have different lengths");
    check_values(s, c.dim, s.rows_begin, where);
  }
  {
    Handle g = open_group(root, "fingerprint", where);
    const std::int64_t parts = read_int(g.get(), "parts", where);
    for (std::int64_t i = 0; i < parts; ++i) {
      FingerprintPart p;
      p.name = read_string(g.get(), "part_" + std::to_string(i), where);
      const std::int64_t bits = read_int(g.get(), p.name, where);
      std::memcpy(&p.hash, &bits, sizeof bits);
      p.description = read_string(g.get(), p.name + "_about", where);
      c.fingerprint.push_back(std::move(p));
    }
  }
  {
    Handle g = open_group(root, "extra", where);
    std::vector<std::string> names;
    check(H5Aiterate2(g.get(), H5_INDEX_NAME, H5_ITER_NATIVE, nullptr, collect_attribute, &names),
          where, "cannot list /extra");
    for (const auto& n : names) {
      Handle a = checked(H5Aopen(g.get(), n.c_str(), H5P_DEFAULT), H5Aclose, where, "cannot read /extra");
      Handle type = checked(H5Aget_type(a.get()), H5Tclose, where, "cannot read /extra");
      if (H5Tget_class(type.get()) == H5T_STRING)
        c.text[n] = read_string(g.get(), n, where);
      else
        c.numbers[n] = read_double(g.get(), n, where);
    }
  }
  return c;
}

namespace {
// The "name = value" items of a part's description ("E = 3.2e+10 Pa, nu = 0.2"), in order;
// an item without a name ("1600 particles") has the name "".
std::vector<std::pair<std::string, std::string>> named_items(const std::string& about) {
  std::vector<std::pair<std::string, std::string>> items;
  for (std::size_t at = 0; at <= about.size();) {
    std::size_t end = about.find(", ", at);
    if (end == std::string::npos) end = about.size();
    const std::string item = about.substr(at, end - at);
    const std::size_t eq = item.find(" = ");
    if (eq != std::string::npos)
      items.emplace_back(item.substr(0, eq), item.substr(eq + 3));
    else
      items.emplace_back("", item);  // "1600 particles": compared by position
    at = end + 2;
  }
  return items;
}

// A value as an older lpm described it: 6 significant digits ("0.333333"), then its unit.
std::string six_digits(const std::string& value) {
  char* end = nullptr;
  const double x = std::strtod(value.c_str(), &end);
  if (end == value.c_str()) return value;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf + std::string(end);
}

// What differs between a part of the checkpoint's fingerprint and the simulation's: the
// values of the items both describe, else both descriptions, with the items the checkpoint
// does not record (an older lpm described the material by E and nu only, to 6 digits).
std::string difference(const FingerprintPart& saved, const FingerprintPart& mine) {
  const auto theirs = named_items(saved.description), ours = named_items(mine.description);
  const auto find = [&](const std::string& name) {
    return std::find_if(theirs.begin(), theirs.end(),
                        [&](const auto& i) { return i.first == name; });
  };
  const auto unnamed = [](const auto& items) {
    std::vector<std::string> v;
    for (const auto& i : items)
      if (i.first.empty()) v.push_back(i.second);
    return v;
  };
  const std::vector<std::string> their_unnamed = unnamed(theirs), our_unnamed = unnamed(ours);
  std::string values, unrecorded;
  const auto add = [&](const std::string& name, const std::string& saved_value,
                       const std::string& value) {
    values += (values.empty() ? ": " : "; ") + (name.empty() ? "" : name + " = ") + saved_value +
              " in the checkpoint, " + value + " in this simulation";
  };
  for (const auto& item : ours)
    if (!item.first.empty() && find(item.first) == theirs.end())
      unrecorded += (unrecorded.empty() ? "" : ", ") + item.first;
  if (their_unnamed.size() == our_unnamed.size()) {
    for (std::size_t k = 0; k < our_unnamed.size(); ++k)
      if (their_unnamed[k] != our_unnamed[k]) add("", their_unnamed[k], our_unnamed[k]);
  } else {
    // Another number of conditions or the like: both descriptions say it.
    return " (checkpoint: " + saved.description + "; this simulation: " + mine.description + ")";
  }
  for (const auto& [name, value] : ours) {
    const auto it = find(name);
    if (name.empty() || it == theirs.end() || it->second == value) continue;
    if (!unrecorded.empty() && six_digits(it->second) == six_digits(value)) continue;
    add(name, it->second, value);
  }
  if (!values.empty()) return values;
  std::string text =
      " (checkpoint: " + saved.description + "; this simulation: " + mine.description + ")";
  if (!unrecorded.empty())
    text += ": the values the checkpoint records agree, so one of " + unrecorded +
            " differs, which the older lpm that wrote it did not record";
  else if (saved.name == "operators")
    text += ": the same lattice and material with bonds cut elsewhere (a precrack or a removal)";
  return text;
}
}  // namespace

void restore_checkpoint(Simulation& sim, const Checkpoint& c, const std::string& path) {
  const std::string where = where_of(path);
  const auto mine = sim.fingerprint(c.time);
  // Every part that differs, reported by the first of them in this order: the lattice and
  // the material set the operators, the parameters (H_S, dt) and the trackers' bounds too.
  static const char* const order[] = {"lattice",  "material", "parameters",
                                      "boundary", "trackers", "operators"};
  std::vector<std::pair<const FingerprintPart*, const FingerprintPart*>> differ;
  for (const auto& p : c.fingerprint) {
    const FingerprintPart* match = nullptr;
    for (const auto& q : mine)
      if (q.name == p.name) match = &q;
    if (!match) throw Error(detail::concat(where, ": unknown fingerprint part '", p.name, "'"));
    if (match->hash != p.hash) differ.emplace_back(&p, match);
  }
  const auto rank = [&](const FingerprintPart* p) {
    return std::find(std::begin(order), std::end(order), p->name) - std::begin(order);
  };
  std::stable_sort(differ.begin(), differ.end(),
                   [&](const auto& a, const auto& b) { return rank(a.first) < rank(b.first); });
  if (!differ.empty()) {
    std::string also;
    for (std::size_t k = 1; k < differ.size(); ++k)
      also += (k == 1 ? "; its " : k + 1 == differ.size() ? " and " : ", ") + differ[k].first->name;
    if (!also.empty()) also += " differ too";
    throw Error(detail::concat(
        where, " does not belong to this simulation: its ", differ[0].first->name, " differs",
        difference(*differ[0].first, *differ[0].second), also,
        ". Restore it into a simulation built by the same script with the same parameters"));
  }
  if (c.fingerprint.size() != mine.size())
    throw Error(detail::concat(where, ": the fingerprint has ", c.fingerprint.size(),
                               " parts, this lpm makes ", mine.size()));
  // To 1e-12: a dt at the spectral limit rounds with the split into processes (its Lanczos
  // sums), 1e-15 or so; a simulation built otherwise differs by far more.
  if (!(std::abs(c.dt - sim.dt()) <= 1e-12 * sim.dt())) {
    char line[120];
    std::snprintf(line, sizeof line,
                  " was written with dt = %.17g s, this simulation has dt = %.17g s", c.dt,
                  sim.dt());
    throw Error(where + line + ": it was built differently (same script and parameters?)");
  }
  sim.restore(c.state);
}

}  // namespace lpm
