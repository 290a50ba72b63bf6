#include "engine/io/hdf5.hpp"

namespace lpm::h5 {

namespace {
// HDF5's own exit handler retries closing objects whose flush fails (a full disk) and then
// prints "HDF5: infinite loop closing library" over the real error. lpm closes every file
// itself, so the handler is switched off before the first HDF5 call of the process.
const bool kNoHdf5Atexit = (H5dont_atexit(), true);

herr_t collect_error(unsigned depth, const H5E_error2_t* error, void* out) {
  auto& message = *static_cast<std::string*>(out);
  if (depth < 3 && error->desc && *error->desc) {
    if (!message.empty()) message += "; ";
    message += error->desc;
  }
  return 0;
}

void write_attribute(hid_t object, const std::string& name, hid_t file_type, hid_t mem_type,
                     const void* value, const std::string& where) {
  const std::string what = "cannot write attribute '" + name + "'";
  const htri_t exists = H5Aexists(object, name.c_str());
  check(exists, where, what);
  if (exists > 0) check(H5Adelete(object, name.c_str()), where, what);
  Handle space = checked(H5Screate(H5S_SCALAR), H5Sclose, where, what);
  Handle attribute =
      checked(H5Acreate2(object, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, where, what);
  check(H5Awrite(attribute.get(), mem_type, value), where, what);
}

Handle open_attribute(hid_t object, const std::string& name, const std::string& where) {
  return checked(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose, where,
                 "no attribute '" + name + "'");
}
}  // namespace

ErrorSilencer::ErrorSilencer() {
  (void)kNoHdf5Atexit;
  H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}
ErrorSilencer::~ErrorSilencer() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

// A failed system call shows in HDF5's stack as "... errno = 28, error message = 'No space
// left on device', buf = ..., offset = 0": the system's reason is then the whole message.
std::string reason() {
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

void fail(const std::string& where, const std::string& what) {
  throw Error(detail::concat(where, ": ", what, ": ", reason()));
}

Handle checked(hid_t id, Handle::Closer close, const std::string& where, const std::string& what) {
  if (id < 0) fail(where, what);
  return Handle(id, close);
}

void check(herr_t status, const std::string& where, const std::string& what) {
  if (status < 0) fail(where, what);
}

void write_attribute(hid_t object, const std::string& name, double value, const std::string& where) {
  write_attribute(object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, where);
}

void write_attribute(hid_t object, const std::string& name, std::int64_t value,
                     const std::string& where) {
  write_attribute(object, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value, where);
}

void write_attribute(hid_t object, const std::string& name, const std::string& value,
                     const std::string& where) {
  const std::string what = "cannot write attribute '" + name + "'";
  Handle type = checked(H5Tcopy(H5T_C_S1), H5Tclose, where, what);
  check(H5Tset_size(type.get(), H5T_VARIABLE), where, what);
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), where, what);
  const char* text = value.c_str();
  write_attribute(object, name, type.get(), type.get(), &text, where);
}

bool has_attribute(hid_t object, const std::string& name, const std::string& where) {
  const htri_t exists = H5Aexists(object, name.c_str());
  check(exists, where, "cannot look up attribute '" + name + "'");
  return exists > 0;
}

double read_double(hid_t object, const std::string& name, const std::string& where) {
  Handle a = open_attribute(object, name, where);
  double v = 0;
  check(H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v), where, "cannot read attribute '" + name + "'");
  return v;
}

std::int64_t read_int(hid_t object, const std::string& name, const std::string& where) {
  Handle a = open_attribute(object, name, where);
  std::int64_t v = 0;
  check(H5Aread(a.get(), H5T_NATIVE_INT64, &v), where, "cannot read attribute '" + name + "'");
  return v;
}

std::string read_string(hid_t object, const std::string& name, const std::string& where) {
  const std::string what = "cannot read attribute '" + name + "'";
  Handle a = open_attribute(object, name, where);
  Handle type = checked(H5Aget_type(a.get()), H5Tclose, where, what);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) <= 0)
    throw Error(detail::concat(where, ": ", what, ": not a variable-length string"));
  char* text = nullptr;
  check(H5Aread(a.get(), type.get(), &text), where, what);
  std::string value = text ? text : "";
  H5free_memory(text);
  return value;
}

void write_dataset(hid_t parent, const std::string& name, hid_t file_type, hid_t mem_type,
                   const void* data, Index rows, int cols, const std::string& where) {
  const std::string what = "cannot write dataset '" + name + "'";
  const hsize_t dims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
  Handle space = checked(H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose, where, what);
  Handle dataset = checked(H5Dcreate2(parent, name.c_str(), file_type, space.get(), H5P_DEFAULT,
                                      H5P_DEFAULT, H5P_DEFAULT),
                           H5Dclose, where, what);
  if (rows > 0)
    check(H5Dwrite(dataset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where, what);
}

void write_matrix(hid_t parent, const std::string& name, const double* data, Index rows, int cols,
                  const std::string& where) {
  write_dataset(parent, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, data, rows, cols, where);
}

void write_index(hid_t parent, const std::string& name, Index n, const std::string& where) {
  std::vector<std::int32_t> index(n);
  for (Index i = 0; i < n; ++i) index[i] = static_cast<std::int32_t>(i);
  write_dataset(parent, name, H5T_STD_I32LE, H5T_NATIVE_INT32, index.data(), n, 1, where);
}

std::vector<hsize_t> dataset_dims(hid_t dataset, const std::string& where) {
  Handle space = checked(H5Dget_space(dataset), H5Sclose, where, "cannot read a dataset's shape");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) fail(where, "cannot read a dataset's shape");
  std::vector<hsize_t> dims(rank);
  if (rank > 0) check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), where,
                      "cannot read a dataset's shape");
  return dims;
}

std::vector<double> read_doubles(hid_t parent, const std::string& name, const std::string& where) {
  const std::string what = "cannot read dataset '" + name + "'";
  Handle set = checked(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose, where, what);
  hsize_t n = 1;
  for (hsize_t d : dataset_dims(set.get(), where)) n *= d;
  std::vector<double> data(n);
  if (n > 0)
    check(H5Dread(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), where,
          what);
  return data;
}

std::vector<double> read_rows(hid_t parent, const std::string& name, Index first, Index count,
                              Index& rows, const std::string& where) {
  const std::string what = "cannot read dataset '" + name + "'";
  Handle set = checked(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose, where, what);
  const std::vector<hsize_t> dims = dataset_dims(set.get(), where);
  if (dims.empty() || dims.size() > 2)
    throw Error(where + ": dataset '" + name + "' is not a list of rows");
  rows = static_cast<Index>(dims[0]);
  const hsize_t cols = dims.size() == 2 ? dims[1] : 1;
  if (first < 0 || count < 0 || first + count > rows)
    throw Error(detail::concat(where, ": dataset '", name, "' has ", rows, " rows, not [", first,
                               ", ", first + count, ")"));
  std::vector<double> data(static_cast<std::size_t>(count) * cols);
  if (count == 0) return data;
  Handle file_space = checked(H5Dget_space(set.get()), H5Sclose, where, what);
  const hsize_t start[2] = {static_cast<hsize_t>(first), 0},
                size[2] = {static_cast<hsize_t>(count), cols};
  check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, size, nullptr), where,
        what);
  Handle mem_space = checked(H5Screate_simple(static_cast<int>(dims.size()), size, nullptr),
                             H5Sclose, where, what);
  check(H5Dread(set.get(), H5T_NATIVE_DOUBLE, mem_space.get(), file_space.get(), H5P_DEFAULT,
                data.data()),
        where, what);
  return data;
}

bool has_link(hid_t parent, const std::string& name, const std::string& where) {
  const htri_t exists = H5Lexists(parent, name.c_str(), H5P_DEFAULT);
  check(exists, where, "cannot look up '" + name + "'");
  return exists > 0;
}

Handle create_group(hid_t parent, const std::string& name, const std::string& where) {
  return checked(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                 where, "cannot create group " + name);
}

Handle open_group(hid_t parent, const std::string& name, const std::string& where) {
  return checked(H5Gopen2(parent, name.c_str(), H5P_DEFAULT), H5Gclose, where,
                 "no group " + name);
}

}  // namespace lpm::h5
