// A read-only view of an HDF5 output file through the C API, for the tests.
#pragma once
#include <doctest/doctest.h>
#include <hdf5.h>

#include <cmath>
#include <string>
#include <vector>

namespace lpm::test {

// A read-only view of an output file through the C API.
class Reader {
 public:
  explicit Reader(const std::string& path) {
    file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    REQUIRE_MESSAGE(file_ >= 0, "cannot open " << path);
  }
  ~Reader() { H5Fclose(file_); }
  bool exists(const std::string& name) const {
    return H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0;
  }
  double attribute(const std::string& object, const std::string& name) const {
    double v = NAN;
    const hid_t a = H5Aopen_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE_MESSAGE(a >= 0, "no attribute " << object << " " << name);
    REQUIRE(H5Aread(a, H5T_NATIVE_DOUBLE, &v) >= 0);  // integers convert
    H5Aclose(a);
    return v;
  }
  std::string text_attribute(const std::string& object, const std::string& name) const {
    const hid_t a = H5Aopen_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE_MESSAGE(a >= 0, "no attribute " << object << " " << name);
    const hid_t type = H5Aget_type(a);
    const hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, H5T_VARIABLE);
    H5Tset_cset(mem, H5Tget_cset(type));
    char* text = nullptr;
    REQUIRE(H5Aread(a, mem, &text) >= 0);
    std::string v = text ? text : "";
    H5free_memory(text);
    H5Tclose(mem);
    H5Tclose(type);
    H5Aclose(a);
    return v;
  }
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

 private:
  hid_t file_ = H5I_INVALID_HID;
};

}  // namespace lpm::test
