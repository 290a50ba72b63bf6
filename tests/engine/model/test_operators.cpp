// The bond operators B, C, P and their transposes (docs/theory.md §3;
// operators.hpp), checked entry by entry against the bond list.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "engine/model/material.hpp"
#include "engine/model/operators.hpp"
#include "../support.hpp"

using namespace lpm;
using lpm::test::block_body;

namespace {

Eigen::MatrixXd dense(const SpMat& m) { return Eigen::MatrixXd(m); }

Eigen::VectorXd unit_vector(const Lattice& l, const Bond& b) {
  const int d = l.dim();
  const Vec& X = l.reference_position();
  Eigen::VectorXd r = X.segment(d * b.i, d) - X.segment(d * b.j, d);
  return r / r.norm();
}

// A few bodies covering 2D, 3D, a notch and a removed particle.
std::vector<Body> sample_bodies() {
  std::vector<Body> bodies;
  const double a = 1e-3;
  bodies.push_back(block_body(Model::PlaneStress, lpm::test::concrete(), a, 5, 4, 1, {0.01, -0.02, 0}, 0.02));
  {
    Body b = block_body(Model::PlaneStrain, lpm::test::steel(), a, 6, 5);
    b.lattice().cut_bonds({3 * a, -a}, {3 * a, 2.5 * a});
    bodies.push_back(std::move(b));
  }
  bodies.push_back(block_body(Model::ThreeD, lpm::test::steel(), a, 3, 4, 3, {0.0, 0.1, -0.05}));
  {
    Body b = block_body(Model::ThreeD, lpm::test::concrete(), a, 4, 3, 3);
    b.lattice().remove_particles([&](const double* x) { return x[0] < a && x[1] < a; });
    bodies.push_back(std::move(b));
  }
  return bodies;
}

}  // namespace

TEST_SUITE("operators") {

TEST_CASE("shapes, sizes and per-bond stiffness") {
  for (const Body& body : sample_bodies()) {
    const Lattice& l = body.lattice();
    const Operators ops = assemble_operators(body);
    const int d = l.dim();
    const Index N = l.count(), nb = static_cast<Index>(l.bonds().size());
    CAPTURE(d);
    CHECK(ops.particles == N);
    CHECK(ops.bonds == nb);
    CHECK(ops.dofs == d * N);
    CHECK(ops.dim == d);
    CHECK(ops.voigt == (d == 2 ? 3 : 6));
    CHECK(ops.B.rows() == nb);
    CHECK(ops.B.cols() == d * N);
    CHECK(ops.Bt.rows() == d * N);
    CHECK(ops.Bt.cols() == nb);
    CHECK(ops.C.rows() == N);
    CHECK(ops.C.cols() == nb);
    CHECK(ops.Ct.rows() == nb);
    CHECK(ops.Ct.cols() == N);
    CHECK(stress_matrix(ops).rows() == ops.voigt * N);
    CHECK(stress_matrix(ops).cols() == nb);
    // Table 1 per bond kind, and the mass rho V of docs/theory.md §3.
    const auto ks = bond_stiffness(body.material(), body.model(), l.spacing(), body.thickness());
    REQUIRE(ops.k.size() == nb);
    for (Index b = 0; b < nb; ++b)
      CHECK(ops.k[b] == (l.bonds()[b].kind == 0 ? ks.k1 : ks.k2));
    CHECK(ops.T == ks.T);
    const double V = d == 2 ? std::pow(l.spacing(), 2) * body.thickness() : std::pow(l.spacing(), 3);
    CHECK(body.particle_volume() == doctest::Approx(V).epsilon(1e-15));
    CHECK(ops.mass == doctest::Approx(body.material().rho * V).epsilon(1e-15));
    CHECK(ops.bond_counts == l.bond_counts());
  }
}

TEST_CASE("B is the half-elongation operator, C the unsigned incidence; nnz as expected") {
  for (const Body& body : sample_bodies()) {
    const Lattice& l = body.lattice();
    const Operators ops = assemble_operators(body);
    const int d = l.dim();
    const Index N = l.count(), nb = ops.bonds;
    Eigen::MatrixXd Bexp = Eigen::MatrixXd::Zero(nb, d * N), Cexp = Eigen::MatrixXd::Zero(N, nb);
    Index nonzero_expected = 0;
    for (Index b = 0; b < nb; ++b) {
      const Bond& bond = l.bonds()[b];
      const Eigen::VectorXd n = unit_vector(l, bond);
      for (int k = 0; k < d; ++k) {
        Bexp(b, d * bond.i + k) = 0.5 * n[k];
        Bexp(b, d * bond.j + k) = -0.5 * n[k];
      }
      // First neighbours have one non-zero direction component, second neighbours two.
      nonzero_expected += 2 * (bond.kind == 0 ? 1 : 2);
      Cexp(bond.i, b) = 1.0;
      Cexp(bond.j, b) = 1.0;
    }
    // Tolerance: n is (X_i - X_j)/|X_i - X_j|, computed the same way up to a few ulp.
    CHECK((dense(ops.B) - Bexp).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK((dense(ops.C) - Cexp).cwiseAbs().maxCoeff() == 0.0);
    // Non-zero values (explicit zeros, if stored, are not counted).
    Index nonzero_B = 0;
    for (int r = 0; r < ops.B.outerSize(); ++r)
      for (SpMat::InnerIterator it(ops.B, r); it; ++it) nonzero_B += it.value() != 0.0;
    CHECK(nonzero_B == nonzero_expected);
    CHECK(ops.B.nonZeros() <= 2 * d * nb);
    CHECK(ops.C.nonZeros() == 2 * nb);
  }
}

TEST_CASE("Bt and Ct are exactly the transposes of B and C") {
  for (const Body& body : sample_bodies()) {
    const Operators ops = assemble_operators(body);
    CHECK((dense(ops.Bt) - dense(ops.B).transpose()).cwiseAbs().maxCoeff() == 0.0);
    CHECK((dense(ops.Ct) - dense(ops.C).transpose()).cwiseAbs().maxCoeff() == 0.0);
  }
}

TEST_CASE("B u for an affine displacement is 1/2 L n.eps.n per bond") {
  // docs/theory.md §3: dl_IJ = 1/2 n.(u_I - u_J); with u = eps X + c, u_I - u_J = eps L n.
  auto rng = lpm::test::seeded_rng(7);
  for (const Body& body : sample_bodies()) {
    const Lattice& l = body.lattice();
    const Operators ops = assemble_operators(body);
    const int d = l.dim();
    const Vec e = lpm::test::random_vec(d * d, rng, -1e-3, 1e-3);
    const Eigen::MatrixXd eps = Eigen::Map<const Eigen::MatrixXd>(e.data(), d, d);  // general
    const Eigen::VectorXd shift = lpm::test::random_vec(d, rng, -1e-3, 1e-3);
    Vec u(ops.dofs);
    for (Index i = 0; i < ops.particles; ++i)
      u.segment(d * i, d) = eps * l.reference_position().segment(d * i, d) + shift;
    const Vec dl = ops.B * u;
    Vec expected(ops.bonds);
    for (Index b = 0; b < ops.bonds; ++b) {
      const Bond& bond = l.bonds()[b];
      const Eigen::VectorXd n = unit_vector(l, bond);
      const double L = (bond.kind == 0 ? 1.0 : std::sqrt(2.0)) * l.spacing();
      expected[b] = 0.5 * L * n.dot(eps * n);
    }
    // Tolerance: u_I - u_J cancels the common part of u (|eps X + c| ~ 1e-3 m) down to
    // dl ~ 1e-3 Dp = 1e-6 m: round-off ~ 1e-16 * 1e-3 / 1e-6 ~ 1e-13 of dl.
    CHECK(lpm::test::rel_diff(dl, expected) < 1e-10);
  }
}

TEST_CASE("P is Eq. 18 with the boundary-corrected volume V* = V n_bonds / n_full") {
  for (const Body& body : sample_bodies()) {
    const Lattice& l = body.lattice();
    const Operators ops = assemble_operators(body);
    const int d = l.dim(), nv = ops.voigt;
    const Index N = ops.particles;
    const double V = body.particle_volume();
    const auto counts = l.bond_counts();
    Eigen::MatrixXd Pexp = Eigen::MatrixXd::Zero(nv * N, ops.bonds);
    for (Index b = 0; b < ops.bonds; ++b) {
      const Bond& bond = l.bonds()[b];
      const Eigen::VectorXd n = unit_vector(l, bond);
      const double L = (bond.kind == 0 ? 1.0 : std::sqrt(2.0)) * l.spacing();
      const auto nn = lpm::test::voigt_dyad(n.data(), d);
      for (int end : {bond.i, bond.j}) {
        const double Vstar = V * counts[end] / l.full_bond_count();
        for (int c = 0; c < nv; ++c) Pexp(c * N + end, b) = -(L / 2) / Vstar * nn[c];
      }
    }
    const Eigen::MatrixXd P = dense(stress_matrix(ops));
    // Tolerance: the same product in another order, a few ulp of the largest entry.
    CHECK((P - Pexp).cwiseAbs().maxCoeff() <= 1e-14 * Pexp.cwiseAbs().maxCoeff());
  }
}

}  // TEST_SUITE
