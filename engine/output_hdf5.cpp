#include "engine/output_hdf5.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <utility>

#include "engine/file_lock.hpp"
#include "engine/xdmf.hpp"

namespace lpm {

namespace {

// HDF5's own exit handler retries closing objects whose flush fails (a full disk) and then
// prints "HDF5: infinite loop closing library" over the real error. lpm closes every file
// itself (and flushes after every sample), so the handler is switched off before the first
// HDF5 call of the process.
const bool kNoHdf5Atexit = (H5dont_atexit(), true);

// HDF5 prints its error stack to stderr by default; the messages are collected into the
// lpm::Error instead. The previous handler is restored so that other HDF5 users in the
// process keep theirs.
class ErrorSilencer {
 public:
  ErrorSilencer() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~ErrorSilencer() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  ErrorSilencer(const ErrorSilencer&) = delete;
  ErrorSilencer& operator=(const ErrorSilencer&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

herr_t collect_error(unsigned depth, const H5E_error2_t* error, void* out) {
  auto& message = *static_cast<std::string*>(out);
  if (depth < 3 && error->desc && *error->desc) {
    if (!message.empty()) message += "; ";
    message += error->desc;
  }
  return 0;
}

// The innermost messages of the current HDF5 error stack (where the failure was detected),
// then clears it.
// A failed system call shows in HDF5's stack as "... errno = 28, error message = 'No space
// left on device', buf = ..., offset = 0": the system's reason is then the whole message.
std::string hdf5_reason() {
  std::string message;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, collect_error, &message);
  H5Eclear2(H5E_DEFAULT);
  const std::string key = "error message = '";
  const auto at = message.find(key);
  if (at != std::string::npos) {
    const auto end = message.find('\'', at + key.size());
    if (end != std::string::npos) return message.substr(at + key.size(), end - at - key.size());
  }
  return message.empty() ? "unknown HDF5 error" : message;
}

// Owns one HDF5 identifier and closes it with the function of its kind.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer close) : id_(id), close_(close) {}
  ~Handle() { reset(); }
  Handle(Handle&& other) noexcept
      : id_(std::exchange(other.id_, H5I_INVALID_HID)), close_(other.close_) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
      close_ = other.close_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  hid_t get() const { return id_; }
  void reset() {
    if (id_ >= 0 && close_) close_(id_);
    id_ = H5I_INVALID_HID;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer close_ = nullptr;
};

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw Error(detail::concat("output file '", path, "': ", what, ": ", hdf5_reason()));
}

Handle checked(hid_t id, Handle::Closer close, const std::string& path, const std::string& what) {
  if (id < 0) fail(path, what);
  return Handle(id, close);
}

void check(herr_t status, const std::string& path, const std::string& what) {
  if (status < 0) fail(path, what);
}

// An attribute written again replaces the old one (/summary keys may be updated).
void write_attribute(hid_t object, const std::string& name, hid_t file_type, hid_t mem_type,
                     const void* value, const std::string& path) {
  const std::string what = "cannot write attribute '" + name + "'";
  const htri_t exists = H5Aexists(object, name.c_str());
  check(exists, path, what);
  if (exists > 0) check(H5Adelete(object, name.c_str()), path, what);
  Handle space = checked(H5Screate(H5S_SCALAR), H5Sclose, path, what);
  Handle attribute =
      checked(H5Acreate2(object, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, path, what);
  check(H5Awrite(attribute.get(), mem_type, value), path, what);
}

void write_attribute(hid_t object, const std::string& name, double value, const std::string& path) {
  write_attribute(object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, path);
}

void write_attribute(hid_t object, const std::string& name, std::int64_t value,
                     const std::string& path) {
  write_attribute(object, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value, path);
}

// Variable-length UTF-8, which h5py reads as str (fixed-length strings come back as bytes).
void write_attribute(hid_t object, const std::string& name, const std::string& value,
                     const std::string& path) {
  const std::string what = "cannot write attribute '" + name + "'";
  Handle type = checked(H5Tcopy(H5T_C_S1), H5Tclose, path, what);
  check(H5Tset_size(type.get(), H5T_VARIABLE), path, what);
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), path, what);
  const char* text = value.c_str();
  write_attribute(object, name, type.get(), type.get(), &text, path);
}

// A contiguous rows x cols dataset (1D when cols == 1), written at once.
void write_matrix(hid_t parent, const std::string& name, const double* data, Index rows, int cols,
                  const std::string& path) {
  const std::string what = "cannot write dataset '" + name + "'";
  const hsize_t dims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
  Handle space = checked(H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose, path, what);
  Handle dataset = checked(H5Dcreate2(parent, name.c_str(), H5T_IEEE_F64LE, space.get(),
                                      H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                           H5Dclose, path, what);
  if (rows > 0) {
    check(H5Dwrite(dataset.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), path,
          what);
  }
}

// 0, 1, ..., n - 1: the Polyvertex connectivity of the XDMF sidecar (xdmf.hpp).
void write_index(hid_t parent, const std::string& name, Index n, const std::string& path) {
  const std::string what = "cannot write dataset '" + name + "'";
  std::vector<std::int32_t> index(n);
  for (Index i = 0; i < n; ++i) index[i] = static_cast<std::int32_t>(i);
  const hsize_t dims[1] = {static_cast<hsize_t>(n)};
  Handle space = checked(H5Screate_simple(1, dims, nullptr), H5Sclose, path, what);
  Handle dataset = checked(H5Dcreate2(parent, name.c_str(), H5T_STD_I32LE, space.get(), H5P_DEFAULT,
                                      H5P_DEFAULT, H5P_DEFAULT),
                           H5Dclose, path, what);
  if (n > 0) {
    check(H5Dwrite(dataset.get(), H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, index.data()),
          path, what);
  }
}

// Creates path (or opens it without truncating when it exists) and removes what it created,
// so that the check leaves no trace.
void probe_writable(const std::string& path, const std::string& subject) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    throw Error(detail::concat("cannot write ", subject, " '", path, "': it is a directory"));
  }
  bool created = false;
  int fd = ::open(path.c_str(), O_WRONLY);
  if (fd < 0 && errno == ENOENT) {
    fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    created = fd >= 0;
  }
  if (fd < 0) {
    const int reason = errno;
    const fs::path parent = fs::path(path).parent_path();
    if (reason == ENOENT && !parent.empty() && !fs::exists(parent, ec)) {
      throw Error(detail::concat("cannot write ", subject, " '", path, "': directory '",
                                 parent.string(), "' does not exist"));
    }
    throw Error(detail::concat("cannot write ", subject, " '", path, "': ", std::strerror(reason)));
  }
  ::close(fd);
  if (created) ::unlink(path.c_str());
}

void check_name(const std::string& name, const std::string& kind, bool allow_slash) {
  const bool bad = name.empty() || name == "." || name.front() == '/' || name.back() == '/' ||
                   name.find("//") != std::string::npos ||
                   (!allow_slash && name.find('/') != std::string::npos);
  LPM_REQUIRE(!bad, "invalid ", kind, " name '", name, "'",
              allow_slash ? " (no leading, trailing or doubled '/')" : " (no '/')");
}

}  // namespace

struct OutputFile::Impl {
  struct Series {
    std::string name;
    int width = 1;
    Handle dataset;
  };

  std::string path, xmf_path;
  int dim = 2;
  Index particles = 0;
  // Held for the file's lifetime; declared before the file so that it is released last.
  FileLock lock;
  // Declared first so that it is closed last, after every object in it.
  Handle file;
  Handle series_group, fields_group, summary_group;
  std::vector<Series> series;
  int total_width = 0;
  Index length = 0;
  int next_frame = 0;  // advances even when a frame fails half-written, so k never repeats
  std::vector<XdmfFrame> frames;

  void flush() { check(H5Fflush(file.get(), H5F_SCOPE_LOCAL), path, "cannot flush"); }
};

OutputFile::OutputFile(const std::string& path, const OutputMeta& meta,
                       const Vec& reference_position)
    : impl_(std::make_unique<Impl>()) {
  LPM_REQUIRE(meta.dim == 2 || meta.dim == 3, "output file '", path, "': dim must be 2 or 3, got ",
              meta.dim);
  LPM_REQUIRE(reference_position.size() % meta.dim == 0, "output file '", path,
              "': reference positions hold ", reference_position.size(),
              " values, not a multiple of dim = ", meta.dim);
  // Particle indices are int elsewhere in the engine (Bond) and int32 in /particles/index.
  LPM_REQUIRE(reference_position.size() / meta.dim <= std::numeric_limits<std::int32_t>::max(),
              "output file '", path, "': too many particles");
  check_writable(path);

  ErrorSilencer silencer;
  Impl& d = *impl_;
  // Before the file is truncated: a second run on this path stops here (file_lock.hpp).
  d.lock = FileLock(path);
  d.path = path;
  d.xmf_path = xdmf_path_for(path);
  d.dim = meta.dim;
  d.particles = reference_position.size() / meta.dim;

  Handle fapl = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, path, "cannot create the file");
#if H5_VERSION_GE(1, 10, 7)
  // No lock held for the run's lifetime, so tools/plot_series.py can read the file while a
  // run still writes it (it is flushed after every sample).
  check(H5Pset_file_locking(fapl.get(), false, true), path, "cannot create the file");
#endif
  // The default (earliest) format bounds are kept on purpose: the newest superblock records
  // "open for writing" and a file whose run was killed would then refuse to open.
  d.file = checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose, path,
                   "cannot create the file");

  const hid_t root = d.file.get();
  write_attribute(root, "format", std::string("lpm-output"), path);
  write_attribute(root, "format_version", std::int64_t{1}, path);
  write_attribute(root, "dim", std::int64_t{meta.dim}, path);
  write_attribute(root, "model", meta.model, path);
  write_attribute(root, "particles", std::int64_t{d.particles}, path);
  write_attribute(root, "spacing", meta.spacing, path);
  write_attribute(root, "thickness", meta.thickness, path);
  write_attribute(root, "E", meta.E, path);
  write_attribute(root, "nu", meta.nu, path);
  write_attribute(root, "rho", meta.rho, path);
  write_attribute(root, "strength", meta.strength, path);
  write_attribute(root, "fracture_energy", meta.fracture_energy, path);
  write_attribute(root, "dt", meta.dt, path);
  write_attribute(root, "regularization", meta.regularization, path);
  write_attribute(root, "lstar", meta.lstar, path);
  write_attribute(root, "H_S", meta.H_S, path);
  write_attribute(root, "tension_only_damage", meta.tension_only_damage, path);
  write_attribute(root, "script", meta.script, path);
  write_attribute(root, "parameters", meta.parameters, path);
  write_attribute(root, "version", meta.version, path);

  auto make_group = [&](const char* name) {
    return checked(H5Gcreate2(root, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, path,
                   std::string("cannot create group ") + name);
  };
  Handle particles_group = make_group("particles");
  write_matrix(particles_group.get(), "reference_position", reference_position.data(), d.particles,
               meta.dim, path);
  write_index(particles_group.get(), "index", d.particles, path);
  d.series_group = make_group("series");
  d.fields_group = make_group("fields");
  d.summary_group = make_group("summary");
  d.flush();
}

OutputFile::~OutputFile() {
  if (!impl_) return;
  ErrorSilencer silencer;
  // Closing flushes; a failure here has nowhere to go and the last explicit flush stands.
  impl_->series.clear();
  impl_->series_group.reset();
  impl_->fields_group.reset();
  impl_->summary_group.reset();
  impl_->file.reset();
  H5Eclear2(H5E_DEFAULT);
}

OutputFile::OutputFile(OutputFile&&) noexcept = default;
OutputFile& OutputFile::operator=(OutputFile&&) noexcept = default;

void OutputFile::check_writable(const std::string& path) {
  LPM_REQUIRE(!path.empty(), "output file path is empty");
  probe_writable(path, "output file");
  // The sidecar is written beside it through a temporary name.
  probe_writable(xdmf_path_for(path) + ".tmp", "XDMF sidecar of output file");
}

void OutputFile::add_series(const std::string& name, int width, const std::string& unit) {
  Impl& d = *impl_;
  check_name(name, "series", true);
  LPM_REQUIRE(width >= 1, "series '", name, "': width must be at least 1, got ", width);
  LPM_REQUIRE(d.length == 0, "series '", name,
              "' declared after the first append_series: declare every column first");
  for (const Impl::Series& s : d.series) {
    const bool clash =
        s.name == name || s.name.starts_with(name + "/") || name.starts_with(s.name + "/");
    LPM_REQUIRE(!clash, "series '", name, "' clashes with series '", s.name, "'");
  }

  ErrorSilencer silencer;
  const std::string what = "cannot create series '" + name + "'";
  const int rank = width == 1 ? 1 : 2;
  const hsize_t dims[2] = {0, static_cast<hsize_t>(width)};
  const hsize_t max_dims[2] = {H5S_UNLIMITED, static_cast<hsize_t>(width)};
  // 256 samples per chunk: a few kB, small enough for short runs, few chunks for long ones.
  const hsize_t chunk[2] = {256, static_cast<hsize_t>(width)};
  Handle space = checked(H5Screate_simple(rank, dims, max_dims), H5Sclose, d.path, what);
  Handle dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, d.path, what);
  check(H5Pset_chunk(dcpl.get(), rank, chunk), d.path, what);
  // A row extended but not yet written (a run killed inside append_series) reads as NaN,
  // not as a plausible zero.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  check(H5Pset_fill_value(dcpl.get(), H5T_NATIVE_DOUBLE, &nan), d.path, what);
  Handle lcpl = checked(H5Pcreate(H5P_LINK_CREATE), H5Pclose, d.path, what);
  check(H5Pset_create_intermediate_group(lcpl.get(), 1), d.path, what);
  Handle dataset = checked(H5Dcreate2(d.series_group.get(), name.c_str(), H5T_IEEE_F64LE,
                                      space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT),
                           H5Dclose, d.path, what);
  if (!unit.empty()) write_attribute(dataset.get(), "unit", unit, d.path);
  d.series.push_back({name, width, std::move(dataset)});
  d.total_width += width;
}

void OutputFile::append_series(const double* row) {
  Impl& d = *impl_;
  LPM_REQUIRE(!d.series.empty() && row, "output file '", d.path,
              "': append_series with no series or no row");
  ErrorSilencer silencer;
  const hsize_t n = static_cast<hsize_t>(d.length);
  const double* column = row;
  for (Impl::Series& s : d.series) {
    const std::string what = "cannot append to series '" + s.name + "'";
    const int rank = s.width == 1 ? 1 : 2;
    const hsize_t extent[2] = {n + 1, static_cast<hsize_t>(s.width)};
    const hsize_t start[2] = {n, 0};
    const hsize_t count[2] = {1, static_cast<hsize_t>(s.width)};
    check(H5Dset_extent(s.dataset.get(), extent), d.path, what);
    Handle file_space = checked(H5Dget_space(s.dataset.get()), H5Sclose, d.path, what);
    check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
          d.path, what);
    Handle mem_space = checked(H5Screate_simple(rank, count, nullptr), H5Sclose, d.path, what);
    check(H5Dwrite(s.dataset.get(), H5T_NATIVE_DOUBLE, mem_space.get(), file_space.get(),
                   H5P_DEFAULT, column),
          d.path, what);
    column += s.width;
  }
  ++d.length;
  d.flush();
}

int OutputFile::series_width() const { return impl_->total_width; }
Index OutputFile::series_length() const { return impl_->length; }

void OutputFile::write_fields(double time, Index step, const std::vector<FieldData>& fields) {
  Impl& d = *impl_;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const FieldData& f = fields[i];
    check_name(f.name, "field", false);
    LPM_REQUIRE(f.rows >= 0 && f.cols >= 1, "field '", f.name, "': bad shape ", f.rows, " x ",
                f.cols);
    LPM_REQUIRE(f.data || f.rows == 0, "field '", f.name, "': no data");
    for (std::size_t j = 0; j < i; ++j) {
      LPM_REQUIRE(fields[j].name != f.name, "field '", f.name, "' given twice in one frame");
    }
  }

  ErrorSilencer silencer;
  XdmfFrame frame{d.next_frame++, time, step, {}};
  const std::string name = std::to_string(frame.index);
  Handle group =
      checked(H5Gcreate2(d.fields_group.get(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
              H5Gclose, d.path, "cannot create group /fields/" + name);
  for (const FieldData& f : fields) {
    write_matrix(group.get(), f.name, f.data, f.rows, f.cols, d.path);
    frame.fields.push_back({f.name, f.rows, f.cols});
  }
  // Written last: a frame without them was cut short (docs/output.md).
  write_attribute(group.get(), "time", time, d.path);
  write_attribute(group.get(), "step", std::int64_t{step}, d.path);
  d.flush();

  d.frames.push_back(std::move(frame));
  write_xdmf(d.xmf_path, d.path, d.dim, d.particles, d.frames);
}

int OutputFile::frame_count() const { return static_cast<int>(impl_->frames.size()); }

void OutputFile::write_summary(const std::string& key, double value) {
  check_name(key, "summary", false);
  ErrorSilencer silencer;
  write_attribute(impl_->summary_group.get(), key, value, impl_->path);
  impl_->flush();
}

void OutputFile::write_summary(const std::string& key, const std::string& value) {
  check_name(key, "summary", false);
  ErrorSilencer silencer;
  write_attribute(impl_->summary_group.get(), key, value, impl_->path);
  impl_->flush();
}

const std::string& OutputFile::path() const { return impl_->path; }
const std::string& OutputFile::xdmf_path() const { return impl_->xmf_path; }

}  // namespace lpm
