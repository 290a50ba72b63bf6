// A read-only view of an HDF5 file through the C API, for the tests of engine/ (the writer),
// scripting/ (run files) and cases/ (summaries): independent of the writer.
#pragma once
#include <doctest/doctest.h>
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace lpm::test {

// A read-only view of a file through the C API, closing what it opens.
class Reader {
 public:
  explicit Reader(const std::string& path) {
    file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    REQUIRE_MESSAGE(file_ >= 0, "cannot open " << path);
  }
  ~Reader() { H5Fclose(file_); }

  bool exists(const std::string& object) const {
    return H5Lexists(file_, object.c_str(), H5P_DEFAULT) > 0;
  }
  bool has_attribute(const std::string& object, const std::string& name) const {
    return H5Aexists_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT) > 0;
  }
  double attribute_double(const std::string& object, const std::string& name) const {
    double value = -1.0;
    const hid_t attr =
        H5Aopen_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(attr >= 0);
    REQUIRE(H5Aread(attr, H5T_NATIVE_DOUBLE, &value) >= 0);
    H5Aclose(attr);
    return value;
  }
  std::int64_t attribute_int(const std::string& object, const std::string& name) const {
    std::int64_t value = -1;
    const hid_t attr =
        H5Aopen_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(attr >= 0);
    const hid_t type = H5Aget_type(attr);
    CHECK(H5Tget_class(type) == H5T_INTEGER);
    H5Tclose(type);
    REQUIRE(H5Aread(attr, H5T_NATIVE_INT64, &value) >= 0);
    H5Aclose(attr);
    return value;
  }
  std::string attribute_string(const std::string& object, const std::string& name) const {
    const hid_t attr =
        H5Aopen_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(attr >= 0);
    const hid_t type = H5Aget_type(attr);
    REQUIRE(H5Tget_class(type) == H5T_STRING);
    REQUIRE(H5Tis_variable_str(type) > 0);
    const hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, H5T_VARIABLE);
    H5Tset_cset(mem, H5Tget_cset(type));
    char* text = nullptr;
    REQUIRE(H5Aread(attr, mem, &text) >= 0);
    std::string value = text ? text : "";
    H5free_memory(text);
    H5Tclose(mem);
    H5Tclose(type);
    H5Aclose(attr);
    return value;
  }
  // Dataset shape and values (row-major).
  std::vector<hsize_t> shape(const std::string& name) const {
    const hid_t ds = H5Dopen2(file_, name.c_str(), H5P_DEFAULT);
    REQUIRE_MESSAGE(ds >= 0, "no dataset " << name);
    const hid_t space = H5Dget_space(ds);
    std::vector<hsize_t> dims(H5Sget_simple_extent_ndims(space));
    H5Sget_simple_extent_dims(space, dims.data(), nullptr);
    H5Sclose(space);
    H5Dclose(ds);
    return dims;
  }
  std::vector<double> values(const std::string& name) const {
    std::size_t count = 1;
    for (hsize_t d : shape(name)) count *= d;
    std::vector<double> out(count);
    const hid_t ds = H5Dopen2(file_, name.c_str(), H5P_DEFAULT);
    if (count > 0)
      REQUIRE(H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0);
    H5Dclose(ds);
    return out;
  }
  bool chunked_and_unlimited(const std::string& name) const {
    const hid_t ds = H5Dopen2(file_, name.c_str(), H5P_DEFAULT);
    const hid_t dcpl = H5Dget_create_plist(ds);
    const bool chunked = H5Pget_layout(dcpl) == H5D_CHUNKED;
    const hid_t space = H5Dget_space(ds);
    hsize_t dims[2], max_dims[2];
    H5Sget_simple_extent_dims(space, dims, max_dims);
    H5Sclose(space);
    H5Pclose(dcpl);
    H5Dclose(ds);
    return chunked && max_dims[0] == H5S_UNLIMITED;
  }

 // The names the scripting and case tests use.
  double attribute(const std::string& object, const std::string& name) const {
    return attribute_double(object, name);
  }
  std::string text_attribute(const std::string& object, const std::string& name) const {
    return attribute_string(object, name);
  }

 private:
  hid_t file_ = H5I_INVALID_HID;
};

}  // namespace lpm::test
