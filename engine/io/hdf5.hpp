// The one thin HDF5 layer of the engine's files (run output, checkpoints, the operator
// export of matrix_io): owned
// identifiers, errors turned into lpm::Error with HDF5's own reason in one line, and the
// few attribute and dataset shapes the files use. `where` names the file in messages, e.g.
// "output file 'run.h5'"; a failure reads "<where>: <what>: <HDF5's reason>".
#pragma once
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "engine/core/types.hpp"

namespace lpm::h5 {

// HDF5 prints its error stack to stderr by default; the messages go into the lpm::Error
// instead. The previous handler is restored so that other HDF5 users in the process keep
// theirs.
class ErrorSilencer {
 public:
  ErrorSilencer();
  ~ErrorSilencer();
  ErrorSilencer(const ErrorSilencer&) = delete;
  ErrorSilencer& operator=(const ErrorSilencer&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// The innermost messages of the current HDF5 error stack, then clears it; a failed system
// call gives the system's reason alone ("No space left on device").
std::string reason();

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
  // Closes now and returns the closer's status, which reset() drops (a file's close writes).
  herr_t close() {
    const herr_t status = id_ >= 0 && close_ ? close_(id_) : 0;
    id_ = H5I_INVALID_HID;
    return status;
  }
  void reset() {
    if (id_ >= 0 && close_) close_(id_);
    id_ = H5I_INVALID_HID;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer close_ = nullptr;
};

[[noreturn]] void fail(const std::string& where, const std::string& what);
Handle checked(hid_t id, Handle::Closer close, const std::string& where, const std::string& what);
void check(herr_t status, const std::string& where, const std::string& what);

// Scalar attributes; writing one again replaces it. Strings are variable-length UTF-8,
// which h5py reads as str.
void write_attribute(hid_t object, const std::string& name, double value, const std::string& where);
void write_attribute(hid_t object, const std::string& name, std::int64_t value,
                     const std::string& where);
void write_attribute(hid_t object, const std::string& name, const std::string& value,
                     const std::string& where);
bool has_attribute(hid_t object, const std::string& name, const std::string& where);
double read_double(hid_t object, const std::string& name, const std::string& where);
std::int64_t read_int(hid_t object, const std::string& name, const std::string& where);
std::string read_string(hid_t object, const std::string& name, const std::string& where);

// A contiguous rows x cols f64 dataset (1D when cols == 1), written at once.
void write_matrix(hid_t parent, const std::string& name, const double* data, Index rows, int cols,
                  const std::string& where);
// Any rows x cols dataset (1D when cols == 1) of the given file and memory types.
void write_dataset(hid_t parent, const std::string& name, hid_t file_type, hid_t mem_type,
                   const void* data, Index rows, int cols, const std::string& where);
// 0, 1, ..., n - 1 as int32.
void write_index(hid_t parent, const std::string& name, Index n, const std::string& where);
// A whole f64 dataset, flattened row-major.
std::vector<double> read_doubles(hid_t parent, const std::string& name, const std::string& where);
// Rows [first, first + count) of an f64 dataset of rows x cols (1D: cols 1), flattened
// row-major; `rows` receives the dataset's row count. Throws when they lie outside it.
std::vector<double> read_rows(hid_t parent, const std::string& name, Index first, Index count,
                              Index& rows, const std::string& where);
// The dimensions of a dataset.
std::vector<hsize_t> dataset_dims(hid_t dataset, const std::string& where);
bool has_link(hid_t parent, const std::string& name, const std::string& where);

Handle create_group(hid_t parent, const std::string& name, const std::string& where);
Handle open_group(hid_t parent, const std::string& name, const std::string& where);

}  // namespace lpm::h5
