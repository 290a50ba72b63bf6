#include "engine/io/matrix_io.hpp"

#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "engine/io/hdf5.hpp"
#include "engine/io/output_paths.hpp"
#include "engine/matrix/stiffness.hpp"

namespace lpm {

namespace {

// ---- Matrix Market --------------------------------------------------------------------

class TextFile {
 public:
  // The lock, taken first (output_paths.hpp), is held until the file is closed.
  explicit TextFile(const std::string& path)
      : path_(path),
        lock_(lock_for_write(path, "operator export")),
        f_(std::fopen(path.c_str(), "w")) {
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
  FileLock lock_;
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

// CSR in the layout scipy.sparse.csr_matrix((data, indices, indptr), shape) reads.
void write_csr(hid_t file, const char* name, const SpMat& A, const std::string& where) {
  LPM_REQUIRE(A.isCompressed(), "matrix '", name, "' is not compressed");
  h5::Handle group = h5::create_group(file, name, where);
  const Index nnz = A.nonZeros();
  h5::write_matrix(group.get(), "data", A.valuePtr(), nnz, 1, where);
  h5::write_dataset(group.get(), "indices", H5T_STD_I32LE, H5T_NATIVE_INT32, A.innerIndexPtr(), nnz, 1,
                    where);
  std::vector<std::int64_t> indptr(A.outerIndexPtr(), A.outerIndexPtr() + A.rows() + 1);
  h5::write_dataset(group.get(), "indptr", H5T_STD_I64LE, H5T_NATIVE_INT64, indptr.data(), A.rows() + 1,
                    1, where);
  const std::int64_t shape[2] = {A.rows(), A.cols()};
  h5::write_dataset(group.get(), "shape", H5T_STD_I64LE, H5T_NATIVE_INT64, shape, 2, 1, where);
  h5::write_attribute(group.get(), "format", std::string("csr"), where);
}

}  // namespace

void write_operators_hdf5(const std::string& path, const Operators& ops, const Arr& D,
                          const Vec& reference_position) {
  LPM_REQUIRE(reference_position.size() == 0 || reference_position.size() == ops.dofs,
              "reference positions have ", reference_position.size(), " entries, expected ",
              ops.dofs);
  const SpMat K = stiffness_matrix(ops, D);  // checks D
  const Arr damage = D.size() ? D : Arr::Zero(ops.particles);
  const Vec mass = mass_vector(ops);
  const std::string where = "cannot write '" + path + "'";
  const FileLock lock = lock_for_write(path, "operator export");
  h5::ErrorSilencer silencer;
  h5::Handle file = h5::checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                                H5Fclose, where,
                                "cannot create the file (does the directory exist and is it writable?)");
  const hid_t f = file.get();
  write_csr(f, "B", ops.B, where);
  write_csr(f, "C", ops.C, where);
  write_csr(f, "P", stress_matrix(ops), where);
  write_csr(f, "K", K, where);
  h5::write_matrix(f, "mass", mass.data(), mass.size(), 1, where);
  h5::write_matrix(f, "k", ops.k.data(), ops.k.size(), 1, where);
  h5::write_matrix(f, "damage", damage.data(), damage.size(), 1, where);
  if (reference_position.size())
    h5::write_matrix(f, "position", reference_position.data(), ops.particles, ops.dim, where);
  h5::write_attribute(f, "T", ops.T, where);
  h5::write_attribute(f, "particle_mass", ops.mass, where);
  h5::write_attribute(f, "dim", std::int64_t{ops.dim}, where);
  h5::write_attribute(f, "voigt", std::int64_t{ops.voigt}, where);
  h5::write_attribute(f, "particles", std::int64_t{ops.particles}, where);
  h5::write_attribute(f, "bonds", std::int64_t{ops.bonds}, where);
  h5::write_attribute(f, "dofs", std::int64_t{ops.dofs}, where);
  h5::check(H5Fflush(f, H5F_SCOPE_GLOBAL), where, "cannot flush");
}

}  // namespace lpm
