#include "engine/io/matrix_io.hpp"

#include <hdf5.h>

#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "engine/matrix/stiffness.hpp"

namespace lpm {

namespace {

// ---- Matrix Market --------------------------------------------------------------------

class TextFile {
 public:
  explicit TextFile(const std::string& path) : path_(path), f_(std::fopen(path.c_str(), "w")) {
    if (!f_) throw Error(detail::concat("cannot write '", path, "': ", std::strerror(errno)));
  }
  ~TextFile() {
    if (f_) std::fclose(f_);
  }
  TextFile(const TextFile&) = delete;
  TextFile& operator=(const TextFile&) = delete;
  void put(const char* s, std::size_t n) {
    if (std::fwrite(s, 1, n, f_) != n) fail();
  }
  void put(const std::string& s) { put(s.data(), s.size()); }
  void close() {
    const int rc = std::fclose(f_);
    f_ = nullptr;
    if (rc != 0) fail();
  }

 private:
  [[noreturn]] void fail() {
    throw Error(detail::concat("cannot write '", path_, "': ", std::strerror(errno)));
  }
  std::string path_;
  std::FILE* f_;
};

// v then sep, in the shortest round-trip form (std::to_chars): the file reads back to the
// same doubles. The buffers below hold the longest forms (20 digits, 24 characters).
template <class T>
char* put(char* p, char* end, T v, char sep) {
  const std::to_chars_result r = std::to_chars(p, end - 1, v);
  LPM_ASSERT(r.ec == std::errc());
  *r.ptr = sep;
  return r.ptr + 1;
}

}  // namespace

void write_matrix_market(const std::string& path, const SpMat& A) {
  TextFile out(path);
  out.put(detail::concat("%%MatrixMarket matrix coordinate real general\n%written by lpm\n",
                         A.rows(), " ", A.cols(), " ", A.nonZeros(), "\n"));
  char line[96];
  char* const end = line + sizeof line;
  for (Index r = 0; r < A.outerSize(); ++r) {
    for (SpMat::InnerIterator it(A, r); it; ++it) {
      char* p = put(line, end, it.row() + 1, ' ');
      p = put(p, end, it.col() + 1, ' ');
      p = put(p, end, it.value(), '\n');
      out.put(line, static_cast<std::size_t>(p - line));
    }
  }
  out.close();
}

void write_matrix_market(const std::string& path, const Vec& v) {
  TextFile out(path);
  out.put(detail::concat("%%MatrixMarket matrix array real general\n%written by lpm\n", v.size(),
                         " 1\n"));
  char line[64];
  char* const end = line + sizeof line;
  for (Index i = 0; i < v.size(); ++i) {
    char* p = put(line, end, v[i], '\n');
    out.put(line, static_cast<std::size_t>(p - line));
  }
  out.close();
}

// ---- HDF5 -------------------------------------------------------------------------------

namespace {

// HDF5 prints its error stack to stderr by default; the failure becomes an lpm::Error instead.
class QuietHdf5 {
 public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

class Id {
 public:
  Id(hid_t id, herr_t (*close)(hid_t), const std::string& path, const std::string& what)
      : id_(id), close_(close) {
    if (id < 0) throw Error(detail::concat("cannot write '", path, "': ", what));
  }
  ~Id() { close_(id_); }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  hid_t get() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

struct Writer {
  std::string path;
  void check(herr_t status, const std::string& what) const {
    if (status < 0) throw Error(detail::concat("cannot write '", path, "': ", what));
  }
  void dataset(hid_t parent, const char* name, hid_t file_type, hid_t mem_type, const void* data,
               Index rows, Index cols = 1) const {
    const std::string what = std::string("dataset '") + name + "'";
    const hsize_t dims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
    Id space(H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose, path, what);
    Id set(H5Dcreate2(parent, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
           H5Dclose, path, what);
    if (rows > 0) check(H5Dwrite(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), what);
  }
  void doubles(hid_t parent, const char* name, const double* data, Index rows,
               Index cols = 1) const {
    dataset(parent, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, data, rows, cols);
  }
  void attribute(hid_t object, const char* name, hid_t file_type, hid_t mem_type,
                 const void* value) const {
    const std::string what = std::string("attribute '") + name + "'";
    Id space(H5Screate(H5S_SCALAR), H5Sclose, path, what);
    Id attr(H5Acreate2(object, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
            path, what);
    check(H5Awrite(attr.get(), mem_type, value), what);
  }
  void attribute(hid_t object, const char* name, double v) const {
    attribute(object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v);
  }
  void attribute(hid_t object, const char* name, std::int64_t v) const {
    attribute(object, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &v);
  }
  void attribute(hid_t object, const char* name, const std::string& v) const {
    const std::string what = std::string("attribute '") + name + "'";
    Id type(H5Tcopy(H5T_C_S1), H5Tclose, path, what);
    check(H5Tset_size(type.get(), H5T_VARIABLE), what);
    check(H5Tset_cset(type.get(), H5T_CSET_UTF8), what);  // h5py reads it as str
    const char* text = v.c_str();
    attribute(object, name, type.get(), type.get(), &text);
  }
  void csr(hid_t file, const char* name, const SpMat& A) const {
    LPM_REQUIRE(A.isCompressed(), "matrix '", name, "' is not compressed");
    Id group(H5Gcreate2(file, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, path,
             std::string("group '") + name + "'");
    const Index nnz = A.nonZeros();
    doubles(group.get(), "data", A.valuePtr(), nnz);
    dataset(group.get(), "indices", H5T_STD_I32LE, H5T_NATIVE_INT32, A.innerIndexPtr(), nnz);
    std::vector<std::int64_t> indptr(A.outerIndexPtr(), A.outerIndexPtr() + A.rows() + 1);
    dataset(group.get(), "indptr", H5T_STD_I64LE, H5T_NATIVE_INT64, indptr.data(), A.rows() + 1);
    const std::int64_t shape[2] = {A.rows(), A.cols()};
    dataset(group.get(), "shape", H5T_STD_I64LE, H5T_NATIVE_INT64, shape, 2);
    attribute(group.get(), "format", std::string("csr"));
  }
};

}  // namespace

void write_operators_hdf5(const std::string& path, const Operators& ops, const Arr& D,
                          const Vec& reference_position) {
  LPM_REQUIRE(reference_position.size() == 0 || reference_position.size() == ops.dofs,
              "reference positions have ", reference_position.size(), " entries, expected ",
              ops.dofs);
  const SpMat K = stiffness_matrix(ops, D);  // checks D
  const Arr damage = D.size() ? D : Arr::Zero(ops.particles);
  const Vec mass = mass_vector(ops);
  QuietHdf5 quiet;
  const Writer w{path};
  Id file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose, path,
          "cannot create the file (does the directory exist and is it writable?)");
  const hid_t f = file.get();
  w.csr(f, "B", ops.B);
  w.csr(f, "C", ops.C);
  w.csr(f, "P", ops.P);
  w.csr(f, "K", K);
  w.doubles(f, "mass", mass.data(), mass.size());
  w.doubles(f, "k", ops.k.data(), ops.k.size());
  w.doubles(f, "damage", damage.data(), damage.size());
  if (reference_position.size())
    w.doubles(f, "position", reference_position.data(), ops.particles, ops.dim);
  w.attribute(f, "T", ops.T);
  w.attribute(f, "particle_mass", ops.mass);
  w.attribute(f, "dim", std::int64_t{ops.dim});
  w.attribute(f, "voigt", std::int64_t{ops.voigt});
  w.attribute(f, "particles", std::int64_t{ops.particles});
  w.attribute(f, "bonds", std::int64_t{ops.bonds});
  w.attribute(f, "dofs", std::int64_t{ops.dofs});
  w.check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flush");
}

}  // namespace lpm
