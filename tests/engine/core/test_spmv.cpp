// engine/spmv: the step's sparse product y = A x against Eigen's, for every operator of the
// 2D and 3D lattices. Equality is exact, not to a tolerance: the kernel forms the same sum
// per row in the same order (one accumulator), which is what makes the step's results
// independent of the thread count.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "engine/model/forces.hpp"
#include "engine/model/operators.hpp"
#include "engine/core/parallel.hpp"
#include "engine/core/spmv.hpp"
#include "../support.hpp"

using namespace lpm;

namespace {
Vec random_vector(Index n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Vec x(n);
  for (Index i = 0; i < n; ++i) x[i] = uni(rng);
  return x;
}

// y = A x by a kernel of spmv.hpp on 1 and then on 2 threads (the thread count restored).
template <class Kernel>
std::pair<Vec, Vec> on_1_and_2_threads(Kernel kernel, const SpMat& A, const Vec& x) {
  Vec y1(A.rows()), y2(A.rows());
  lpm::test::on_threads(1, [&] { kernel(A, x, y1); });
  lpm::test::on_threads(2, [&] { kernel(A, x, y2); });
  return {y1, y2};
}
}  // namespace

TEST_CASE("multiply(A, x, y) equals Eigen's A * x bit for bit, on 1 and 2 threads") {
  const double a = 1e-3;
  struct Named {
    const char* name;
    Body body;
  };
  std::vector<Named> bodies;
  // Large enough (> 4096 rows) that the product is split into chunks.
  bodies.push_back({"plane stress, notched",
                    lpm::test::block_body(Model::PlaneStress, lpm::test::steel(), a, 80, 70)});
  bodies.back().body.lattice().cut_bonds({30 * a, -a}, {30 * a, 20.2 * a});
  bodies.push_back({"3D", lpm::test::block_body(Model::ThreeD, lpm::test::concrete(), a, 17, 17, 17)});
  for (auto& b : bodies) {
    const Operators ops = assemble_operators(b.body);
    const SpMat P = stress_matrix(ops);  // the matrix form's P (the step uses its factors)
    const std::pair<const char*, const SpMat*> mats[] = {
        {"B", &ops.B}, {"Bt", &ops.Bt}, {"C", &ops.C}, {"Ct", &ops.Ct}, {"P", &P}};
    for (const auto& [name, A] : mats) {
      INFO(b.name << ", " << name);
      REQUIRE(A->rows() > 4096);
      const Vec x = random_vector(A->cols(), 7);
      const Vec ref = *A * x;
      const auto [y1, y2] = on_1_and_2_threads(multiply, *A, x);
      CHECK((y1 - ref).cwiseAbs().maxCoeff() == 0.0);
      CHECK((y2 - ref).cwiseAbs().maxCoeff() == 0.0);
    }
  }
}

namespace {
using lpm::test::same_bits;

// x with exact -0.0 in a third of the entries: sums of -0.0 alone are where an accumulator
// that does not start at +0.0 (e.g. x_i + x_j without the leading 0.0) gives other bits.
Vec with_negative_zeros(Vec x) {
  for (Index i = 0; i < x.size(); i += 3) x[i] = -0.0;
  for (Index i = 1; i < x.size(); i += 7) x[i] = -0.0;
  return x;
}
}  // namespace

TEST_CASE("multiply_pattern and multiply_pairs on the incidence C and C^T equal Eigen's product bit for bit") {
  // C holds ones only (docs/theory.md §3), so skipping the values must not
  // change a bit: 1 * x_j == x_j in IEEE arithmetic and the order of the sum is kept.
  const double a = 1e-3;
  Body notched = lpm::test::block_body(Model::PlaneStrain, lpm::test::concrete(), a, 80, 70);
  notched.lattice().cut_bonds({30 * a, -a}, {30 * a, 20.2 * a});
  const Body cube = lpm::test::block_body(Model::ThreeD, lpm::test::concrete(), a, 17, 17, 17);
  for (const Body* b : {static_cast<const Body*>(&notched), &cube}) {
    const Operators ops = assemble_operators(*b);
    CHECK(unit_values(ops.C));
    CHECK(unit_values(ops.Ct));
    CHECK_FALSE(unit_values(ops.B));  // +-n/2: the check can fail
    CHECK(two_per_row(ops.Ct));        // a bond's two ends
    CHECK_FALSE(two_per_row(ops.C));
    {
      const Vec x = with_negative_zeros(random_vector(ops.Ct.cols(), 13));
      const Vec ref = ops.Ct * x;
      Index both_negative_zero = 0;  // rows whose sum is of two -0.0: the case that tells
      for (Index r = 0; r < ref.size(); ++r) both_negative_zero += ref[r] == 0.0 && !std::signbit(ref[r]);
      REQUIRE(both_negative_zero > 0);
      const auto [y1, y2] = on_1_and_2_threads(multiply_pairs, ops.Ct, x);
      CHECK(same_bits(y1, ref));
      CHECK(same_bits(y2, ref));
    }
    for (const SpMat* A : {&ops.C, &ops.Ct}) {
      const Vec x = with_negative_zeros(random_vector(A->cols(), 11));
      const Vec ref = *A * x;
      const auto [y1, y2] = on_1_and_2_threads(multiply_pattern, *A, x);
      CHECK(same_bits(y1, ref));
      CHECK(same_bits(y2, ref));
    }
  }
}

TEST_CASE("InternalForce falls back to the full product when C is edited away from ones") {
  // Operators are plain data in the C++ API; a C scaled by hand must still be honoured.
  const double a = 1e-3;
  const Body body = lpm::test::block_body(Model::PlaneStrain, lpm::test::concrete(), a, 12, 10);
  Operators ops = assemble_operators(body);
  REQUIRE(ops.T != 0.0);
  Operators scaled = ops;
  scaled.C *= 2.0;
  scaled.Ct *= 2.0;
  InternalForce plain(ops), edited(scaled);
  const Vec u = random_vector(ops.dofs, 3) * 1e-6;
  Vec F1(ops.dofs), F2(ops.dofs);
  plain.compute(u, F1);
  edited.compute(u, F2);
  // S doubles and the C^T product doubles: the non-local part of f is 4x, so F differs.
  // Doubling is exact, so S compares exactly; for F, 1e-3 is far below the change (the
  // change measured 6% here, concrete nu = 0.2) and far above round-off.
  CHECK((edited.nonlocal_sum() - 2.0 * plain.nonlocal_sum()).cwiseAbs().maxCoeff() == 0.0);
  CHECK((F2 - F1).norm() > 1e-3 * F1.norm());
}
