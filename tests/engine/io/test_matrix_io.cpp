// Matrix export (matrix_io.hpp): Matrix Market files read back to the same doubles, and the
// HDF5 file's CSR groups rebuild B, C, P and K, with K = K(D) reassembled from the file's own
// B, C, k, T and damage — the formula a user applies in scipy — and read with the HDF5 C API,
// independently of the writer.
#include <doctest/doctest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "engine/io/matrix_io.hpp"
#include "engine/matrix/stiffness.hpp"
#include "../support.hpp"

using namespace lpm;
using lpm::test::block_body;
namespace fs = std::filesystem;

using lpm::test::TempDir;

namespace {

// A Matrix Market reader for the two formats written (coordinate and array, real general).
struct MarketFile {
  std::string header;
  Index rows = 0, cols = 0, entries = 0;
  std::vector<Eigen::Triplet<double, int>> triplets;
  std::vector<double> values;
};
MarketFile read_market(const std::string& path) {
  std::ifstream in(path);
  REQUIRE(in.good());
  MarketFile m;
  std::getline(in, m.header);
  std::string line;
  while (std::getline(in, line) && !line.empty() && line[0] == '%') {
  }
  std::istringstream size(line);
  const bool coordinate = m.header.find("coordinate") != std::string::npos;
  size >> m.rows >> m.cols;
  if (coordinate) size >> m.entries;
  if (coordinate) {
    for (Index k = 0; k < m.entries; ++k) {
      long i, j;
      std::string v;
      in >> i >> j >> v;
      m.triplets.emplace_back(static_cast<int>(i - 1), static_cast<int>(j - 1), std::stod(v));
    }
  } else {
    std::string v;
    while (in >> v) m.values.push_back(std::stod(v));
  }
  return m;
}

template <class T>
std::vector<T> read_dataset(hid_t file, const std::string& name, hid_t mem_type) {
  const hid_t set = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  REQUIRE(set >= 0);
  const hid_t space = H5Dget_space(set);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  std::vector<T> out(static_cast<std::size_t>(n));
  if (n > 0) REQUIRE(H5Dread(set, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0);
  H5Sclose(space);
  H5Dclose(set);
  return out;
}

template <class T>
T read_attribute(hid_t object, const char* name, hid_t mem_type) {
  const hid_t attr = H5Aopen(object, name, H5P_DEFAULT);
  REQUIRE(attr >= 0);
  T value{};
  REQUIRE(H5Aread(attr, mem_type, &value) >= 0);
  H5Aclose(attr);
  return value;
}

// /<group> as scipy builds it: csr_matrix((data, indices, indptr), shape=shape).
SpMat read_csr(hid_t file, const std::string& group) {
  const auto data = read_dataset<double>(file, group + "/data", H5T_NATIVE_DOUBLE);
  const auto indices = read_dataset<std::int32_t>(file, group + "/indices", H5T_NATIVE_INT32);
  const auto indptr = read_dataset<std::int64_t>(file, group + "/indptr", H5T_NATIVE_INT64);
  const auto shape = read_dataset<std::int64_t>(file, group + "/shape", H5T_NATIVE_INT64);
  REQUIRE(shape.size() == 2);
  REQUIRE(indptr.size() == static_cast<std::size_t>(shape[0] + 1));
  REQUIRE(static_cast<std::size_t>(indptr.back()) == data.size());
  std::vector<Eigen::Triplet<double, int>> t;
  for (std::int64_t r = 0; r < shape[0]; ++r)
    for (std::int64_t k = indptr[r]; k < indptr[r + 1]; ++k)
      t.emplace_back(static_cast<int>(r), indices[k], data[k]);
  SpMat A(shape[0], shape[1]);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

bool same(const SpMat& a, const SpMat& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && SpMat(a - b).norm() == 0.0;
}

}  // namespace

TEST_SUITE("matrix_io") {

TEST_CASE("Matrix Market: K and a vector read back to the same doubles") {
  TempDir dir("matrix_io_mm");
  auto rng = lpm::test::seeded_rng(515);
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 6, 5);
  const Operators ops = assemble_operators(body);
  const Arr D = lpm::test::random_arr(ops.particles, rng, 0.0, 1.0);
  const SpMat K = stiffness_matrix(ops, D);
  write_matrix_market(dir.file("K.mtx"), K);
  const MarketFile m = read_market(dir.file("K.mtx"));
  CHECK(m.header == "%%MatrixMarket matrix coordinate real general");
  CHECK(m.rows == ops.dofs);
  CHECK(m.cols == ops.dofs);
  CHECK(m.entries == K.nonZeros());
  SpMat back(m.rows, m.cols);
  back.setFromTriplets(m.triplets.begin(), m.triplets.end());
  CHECK(same(back, K));  // shortest round-trip decimal form: bit for bit

  const Vec v = lpm::test::random_vec(17, rng, -1e300, 1e300);
  write_matrix_market(dir.file("v.mtx"), v);
  const MarketFile mv = read_market(dir.file("v.mtx"));
  CHECK(mv.header == "%%MatrixMarket matrix array real general");
  CHECK(mv.rows == 17);
  CHECK(mv.cols == 1);
  REQUIRE(mv.values.size() == 17);
  for (Index i = 0; i < 17; ++i) CHECK(mv.values[i] == v[i]);
}

TEST_CASE("HDF5: every operator in CSR, and K rebuilt from the file's own B, C, k, T, damage") {
  TempDir dir("matrix_io_h5");
  auto rng = lpm::test::seeded_rng(616);
  for (Model model : {Model::PlaneStress, Model::ThreeD}) {
    CAPTURE(to_string(model));
    Body body = model == Model::ThreeD ? block_body(model, lpm::test::steel(), 1e-3, 4, 3, 3)
                                       : block_body(model, lpm::test::concrete(), 1e-3, 7, 5, 1, {0, 0, 0}, 0.01);
    const Operators ops = assemble_operators(body);
    const Arr D = lpm::test::random_arr(ops.particles, rng, 0.0, 1.0);
    const std::string path = dir.file("ops_" + to_string(model) + ".h5");
    write_operators_hdf5(path, ops, D, body.lattice().reference_position());
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    REQUIRE(f >= 0);
    const SpMat B = read_csr(f, "B"), C = read_csr(f, "C"), P = read_csr(f, "P"), K = read_csr(f, "K");
    CHECK(same(B, ops.B));
    CHECK(same(C, ops.C));
    CHECK(same(P, stress_matrix(ops)));
    CHECK(same(K, stiffness_matrix(ops, D)));
    const auto mass = read_dataset<double>(f, "mass", H5T_NATIVE_DOUBLE);
    const auto k = read_dataset<double>(f, "k", H5T_NATIVE_DOUBLE);
    const auto damage = read_dataset<double>(f, "damage", H5T_NATIVE_DOUBLE);
    const auto position = read_dataset<double>(f, "position", H5T_NATIVE_DOUBLE);
    const double T = read_attribute<double>(f, "T", H5T_NATIVE_DOUBLE);
    CHECK(T == ops.T);
    CHECK(read_attribute<std::int64_t>(f, "dim", H5T_NATIVE_INT64) == ops.dim);
    CHECK(read_attribute<std::int64_t>(f, "dofs", H5T_NATIVE_INT64) == ops.dofs);
    CHECK(read_attribute<std::int64_t>(f, "bonds", H5T_NATIVE_INT64) == ops.bonds);
    CHECK(read_attribute<double>(f, "particle_mass", H5T_NATIVE_DOUBLE) == ops.mass);
    REQUIRE(mass.size() == static_cast<std::size_t>(ops.dofs));
    CHECK(mass[0] == ops.mass);
    REQUIRE(damage.size() == static_cast<std::size_t>(ops.particles));
    REQUIRE(position.size() == static_cast<std::size_t>(ops.dofs));
    CHECK(position[1] == body.lattice().reference_position()[1]);
    // K = 2 B^T [diag(k (1 - D_b)) + (T/2) C^T diag(1 - D) C] B from the file alone
    // (docs/theory.md §3), against the stored K: the same sums in another order, round-off.
    const Eigen::Map<const Vec> kv(k.data(), static_cast<Index>(k.size()));
    const Eigen::Map<const Vec> Dv(damage.data(), static_cast<Index>(damage.size()));
    const SpMat Ct = C.transpose();
    const Vec Db = 0.5 * (Ct * Dv);
    const Vec kd = kv.array() * (1.0 - Db.array());
    const Vec intact = 1.0 - Dv.array();
    const SpMat inner = SpMat(kd.asDiagonal()) + 0.5 * T * SpMat(Ct * intact.asDiagonal() * C);
    const SpMat rebuilt = 2.0 * SpMat(SpMat(B.transpose()) * inner * B);
    double kmax = 0;
    for (Index r = 0; r < K.outerSize(); ++r)
      for (SpMat::InnerIterator it(K, r); it; ++it) kmax = std::max(kmax, std::abs(it.value()));
    // ~50 terms of size max|K| per entry: 50 eps max|K|.
    CHECK(SpMat(rebuilt - K).coeffs().cwiseAbs().maxCoeff() <= 50 * std::numeric_limits<double>::epsilon() * kmax);
    H5Fclose(f);
  }
}

TEST_CASE("an unwritable path is an lpm::Error naming it") {
  Body body = block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 3, 3);
  const Operators ops = assemble_operators(body);
  const std::string bad = "/nonexistent-dir-lpm/K.mtx";
  CHECK_THROWS_WITH_AS(write_matrix_market(bad, stiffness_matrix(ops)), doctest::Contains(bad.c_str()), Error);
  CHECK_THROWS_WITH_AS(write_matrix_market(bad, Vec(Vec::Ones(3))), doctest::Contains(bad.c_str()), Error);
  CHECK_THROWS_WITH_AS(write_operators_hdf5("/nonexistent-dir-lpm/ops.h5", ops),
                       doctest::Contains("/nonexistent-dir-lpm/ops.h5"), Error);
}

}  // TEST_SUITE
