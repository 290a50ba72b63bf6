// The factored B and B^T products against the CSR ones (engine/model/directional.hpp).
#include <doctest/doctest.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <utility>

#include "engine/core/parallel.hpp"
#include "engine/core/spmv.hpp"
#include "engine/model/directional.hpp"
#include "../support.hpp"

using namespace lpm;

using lpm::test::same_bits;

TEST_CASE("multiply_B and multiply_Bt equal the CSR products bit for bit, on 1 and 2 threads") {
  // Same terms in the same order (directional.hpp); the zeros the CSR leaves out add +-0.
  // Bodies with removed particles and cut bonds, so rows of every length occur, and more than
  // 4096 rows, so that the parallel split is used.
  const double a = 1e-3;
  std::vector<Body> bodies;
  bodies.push_back(lpm::test::block_body(Model::PlaneStress, lpm::test::steel(), a, 80, 70, 1, {0.013, -0.02, 0}));
  bodies.back().lattice().cut_bonds({30 * a, -a}, {30 * a, 20.2 * a});
  bodies.push_back(lpm::test::block_body(Model::ThreeD, lpm::test::concrete(), a, 17, 17, 17));
  bodies.back().lattice().remove_particles([&](const double* x) { return x[0] < 4.1 * a && x[2] > 9.2 * a; });
  bodies.back().lattice().cut_bonds({{8.5 * a, -a, -a}}, {{8.5 * a, 6.3 * a, -a}}, {{8.5 * a, -a, 20 * a}});
  std::mt19937_64 rng(5);
  for (const Body& body : bodies) {
    const Operators ops = assemble_operators(body);
    REQUIRE(has_directions(ops));
    REQUIRE(ops.bonds > 4096);
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-3, 1e-3);
    const Vec f = lpm::test::random_vec(ops.bonds, rng, -1.0, 1.0);
    Vec dl_csr(ops.bonds), F_csr(ops.dofs);
    multiply(ops.B, u, dl_csr);
    multiply(ops.Bt, f, F_csr);
    for (int t : {1, 2}) {
      Vec dl(ops.bonds), F(ops.dofs);
      lpm::test::on_threads(t, [&] {
        multiply_B(ops, u, dl);
        multiply_Bt(ops, f, F);
      });
      CAPTURE(body.dim());
      CAPTURE(t);
      CHECK(same_bits(dl, dl_csr));
      CHECK(same_bits(F, F_csr));
    }
  }
}

TEST_CASE("B's rows are 1/2 n of the exact lattice direction, signed from j to i") {
  // Eq. 3 with n_IJ = (X_I - X_J) / |X_I - X_J|: the codes' directions and signs must give
  // it to round-off of the coordinates (a wrong sign or direction is an O(1) error).
  for (Model model : {Model::PlaneStrain, Model::ThreeD}) {
    Body body = dimension(model) == 2 ? lpm::test::block_body(model, lpm::test::steel(), 1e-3, 7, 6, 1, {0.5, 0.25, 0})
                                      : lpm::test::block_body(model, lpm::test::steel(), 1e-3, 4, 5, 3, {0.5, 0.25, -1});
    const Operators ops = assemble_operators(body);
    const Lattice& l = body.lattice();
    const int d = l.dim();
    const Eigen::MatrixXd B = Eigen::MatrixXd(ops.B);
    double worst = 0.0;
    for (Index b = 0; b < ops.bonds; ++b) {
      const Bond& bond = l.bonds()[b];
      Eigen::VectorXd n = l.reference_position().segment(bond.i * d, d) - l.reference_position().segment(bond.j * d, d);
      n.normalize();
      for (int a = 0; a < d; ++a) {
        worst = std::max(worst, std::abs(B(b, bond.i * d + a) - 0.5 * n[a]));
        worst = std::max(worst, std::abs(B(b, bond.j * d + a) + 0.5 * n[a]));
      }
    }
    // Coordinates near 0.5 m with Dp = 1 mm: their differences carry ~1e-16 x 500 relative error.
    CHECK(worst < 1e-12);
  }
}

TEST_CASE("B and B^T built later from the operators alone equal those assembled with the rest") {
  // Simulation assembles without the CSR B (the step uses the factored form) and builds it
  // on the first operators() call: the same arrays as assemble_operators(body) makes.
  Body body = lpm::test::block_body(Model::ThreeD, lpm::test::concrete(), 1e-3, 7, 6, 5);
  body.lattice().remove_particles([](const double* x) { return x[0] < 2.1e-3 && x[1] < 3.1e-3; });
  const Operators eager = assemble_operators(body);
  Operators later = assemble_operators(body, /*with_B_csr=*/false);
  CHECK(later.B.nonZeros() == 0);
  CHECK(has_directions(later));
  assemble_B_csr(later);
  for (const auto& [a, b] : {std::pair{&eager.B, &later.B}, std::pair{&eager.Bt, &later.Bt}}) {
    REQUIRE(a->rows() == b->rows());
    REQUIRE(a->nonZeros() == b->nonZeros());
    CHECK(std::equal(a->outerIndexPtr(), a->outerIndexPtr() + a->rows() + 1, b->outerIndexPtr()));
    CHECK(std::equal(a->innerIndexPtr(), a->innerIndexPtr() + a->nonZeros(), b->innerIndexPtr()));
    CHECK(std::memcmp(a->valuePtr(), b->valuePtr(), sizeof(double) * a->nonZeros()) == 0);
  }
}
