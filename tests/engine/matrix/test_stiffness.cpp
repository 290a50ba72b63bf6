// The stiffness matrix K(D) of stiffness.hpp (docs/theory.md §3):
//   K(D) = 2 B^T [diag(k (1 - D_b)) + (T/2) C^T diag(1 - D) C] B,  F = -K(D) u,
// symmetric for every damage field, null on the linearised rigid motions, and the same map
// as the dynamic force path (InternalForce through Simulation::internal_force).
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "engine/model/forces.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/matrix/stiffness.hpp"
#include "../support.hpp"

using namespace lpm;
using lpm::test::block_body;
using lpm::test::with_nu;

namespace {

constexpr double eps = std::numeric_limits<double>::epsilon();

using Case = lpm::test::NamedBody;

// 2D with T < 0, T = 0 and T > 0, a notch, a removed corner, and 3D with T < 0 and T > 0.
std::vector<Case> cases() {
  const double a = 1e-3;
  std::vector<Case> out;
  out.push_back({"plane stress nu=0.2 (T<0)",
                 block_body(Model::PlaneStress, lpm::test::concrete(), a, 7, 6, 1, {0.0, 0.0, 0.0}, 0.01)});
  out.push_back({"plane stress nu=1/3 (T=0)",
                 block_body(Model::PlaneStress, with_nu(lpm::test::steel(), 1.0 / 3.0), a, 6, 6)});
  out.push_back({"plane strain nu=0.3 (T>0), notched",
                 block_body(Model::PlaneStrain, lpm::test::steel(), a, 8, 6)});
  out.back().body.lattice().cut_bonds({4 * a, -a}, {4 * a, 3.2 * a});
  out.push_back({"3D nu=0.2 (T<0), corner removed",
                 block_body(Model::ThreeD, lpm::test::concrete(), a, 4, 4, 3)});
  out.back().body.lattice().remove_particles([&](const double* x) { return x[0] < a && x[1] < a; });
  out.push_back({"3D nu=0.3 (T>0)", block_body(Model::ThreeD, lpm::test::steel(), a, 3, 4, 3)});
  return out;
}

double max_abs(const SpMat& A) {
  double m = 0;
  for (Index r = 0; r < A.outerSize(); ++r)
    for (SpMat::InnerIterator it(A, r); it; ++it) m = std::max(m, std::abs(it.value()));
  return m;
}

// A damage field with values spread over [0, 1], including exact 0 and 1.
Arr random_damage(Index n, std::mt19937_64& rng) {
  Arr D = lpm::test::random_arr(n, rng, -0.3, 1.3);
  return D.max(0.0).min(1.0);
}

}  // namespace

TEST_SUITE("stiffness") {

TEST_CASE("K(D) is symmetric for random damage fields") {
  auto rng = lpm::test::seeded_rng(20240611);
  for (const Case& c : cases()) {
    CAPTURE(c.name);
    const Operators ops = assemble_operators(c.body);
    for (int trial = 0; trial < 5; ++trial) {
      const Arr D = trial == 0 ? Arr::Zero(ops.particles) : random_damage(ops.particles, rng);
      const SpMat K = stiffness_matrix(ops, D);
      REQUIRE(K.rows() == ops.dofs);
      REQUIRE(K.cols() == ops.dofs);
      const SpMat Kt = K.transpose();
      // The mirrored entries are the same sum of the same products, formed in another order:
      // each is a sum of at most ~40 terms (bond part and non-local part over the 5 x 5 or
      // 5 x 5 x 5 stencil), none larger than max|K|, so they differ by at most ~40 eps max|K|.
      CHECK(max_abs(SpMat(K - Kt)) <= 40 * eps * max_abs(K));
    }
  }
}

TEST_CASE("K(D) u = -F(u) of the dynamic force path, for random u and D") {
  auto rng = lpm::test::seeded_rng(77001);
  for (Case& c : cases()) {
    CAPTURE(c.name);
    SimulationOptions elastic;
    elastic.damage = false;
    Simulation sim(std::move(c.body), elastic);
    const Operators& ops = sim.operators();
    for (int trial = 0; trial < 4; ++trial) {
      const Arr D = trial == 0 ? Arr::Zero(ops.particles) : random_damage(ops.particles, rng);
      sim.set_damage(D);
      const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-6, 1e-6);
      Vec F;
      sim.internal_force(u, F);
      const SpMat K = stiffness_matrix(ops, D);
      // The same sums by two routes (B u, C dl, C^T, B^T products vs one assembled matrix):
      // round-off of ~50 terms of size max|K| max|u| per entry.
      const double scale = max_abs(K) * u.cwiseAbs().maxCoeff();
      CHECK(lpm::test::max_abs(K * u + F) <= 50 * eps * scale);
      // Stored energy for a frozen damage field: 1/2 u^T K u = W (docs/theory.md §2).
      InternalForce force(ops);
      force.set_damage(D);
      const double W = force.strain_energy(u);
      CHECK(0.5 * u.dot(K * u) == doctest::Approx(W).epsilon(1e-12));
    }
  }
}

TEST_CASE("two particles, one bond: K by hand") {
  // x-aligned pair at distance a: dl = (u1x - u2x)/2, S_1 = S_2 = dl, so
  // W = k dl^2 + T/2 (S_1^2 + S_2^2) = (k + T) (u1x - u2x)^2 / 4 and K_xx = (k + T)/2 [1 -1; -1 1].
  // With damage D_1, D_2: (k (1 - (D_1 + D_2)/2) + T/2 (2 - D_1 - D_2)) / 2.
  const double a = 1e-3;
  Body body(Lattice(2, a, {0, 0, 2 * a, a}), lpm::test::concrete(), Model::PlaneStress, 0.01);
  const Operators ops = assemble_operators(body);
  REQUIRE(ops.bonds == 1);
  const double k = ops.k[0], T = ops.T;
  REQUIRE(T != 0.0);
  for (const auto& [D1, D2] : std::vector<std::pair<double, double>>{{0, 0}, {0.3, 0.8}, {1, 0}, {1, 1}}) {
    Arr D(2);
    D << D1, D2;
    const Eigen::MatrixXd K = Eigen::MatrixXd(stiffness_matrix(ops, D));
    const double kxx = (k * (1 - 0.5 * (D1 + D2)) + 0.5 * T * (2 - D1 - D2)) / 2;
    Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(4, 4);
    expected(0, 0) = expected(2, 2) = kxx;
    expected(0, 2) = expected(2, 0) = -kxx;
    // A handful of flops on values of size k: a few ulp.
    CHECK((K - expected).cwiseAbs().maxCoeff() <= 8 * eps * k);
  }
}

TEST_CASE("rigid motions are in the null space of K(D) for every damage field") {
  // B R = 0 exactly in exact arithmetic: a translation has u_I = u_J, a rotation
  // n . (w x (X_I - X_J)) = L n . (w x n) = 0. So K(D) R = 0 for every D.
  auto rng = lpm::test::seeded_rng(31337);
  for (const Case& c : cases()) {
    CAPTURE(c.name);
    const Operators ops = assemble_operators(c.body);
    const Vec& X = c.body.lattice().reference_position();
    const Eigen::MatrixXd R = rigid_body_modes(X, ops.dim);
    REQUIRE(R.cols() == (ops.dim == 2 ? 3 : 6));
    // Orthonormal columns (QR), to round-off.
    CHECK((R.transpose() * R - Eigen::MatrixXd::Identity(R.cols(), R.cols())).cwiseAbs().maxCoeff() <
          100 * eps);
    for (int trial = 0; trial < 3; ++trial) {
      const Arr D = trial == 0 ? Arr::Zero(ops.particles) : random_damage(ops.particles, rng);
      const SpMat K = stiffness_matrix(ops, D);
      // |R| entries <= 1 and each row of K has ~50 entries: round-off ~50 eps max|K|; a random
      // non-rigid motion with max|v| = 1 gives |K v| ~ 0.8 max|K| on these lattices.
      CHECK((K * R).cwiseAbs().maxCoeff() <= 50 * eps * max_abs(K));
    }
  }
}

TEST_CASE("mass vector is rho V per dof") {
  const Body body = block_body(Model::PlaneStress, lpm::test::steel(), 2e-3, 3, 2, 1, {0, 0, 0}, 0.01);
  const Operators ops = assemble_operators(body);
  const Vec m = mass_vector(ops);
  REQUIRE(m.size() == ops.dofs);
  // rho V = 8000 kg/m^3 x (2 mm)^2 x 10 mm, exact to one rounding per factor.
  CHECK((m.array() == ops.mass).all());
  CHECK(ops.mass == doctest::Approx(8000.0 * 4e-6 * 0.01).epsilon(4 * eps));
}

TEST_CASE("invalid damage is refused") {
  const Body body = block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 3, 3);
  const Operators ops = assemble_operators(body);
  CHECK_THROWS_AS(stiffness_matrix(ops, Arr::Zero(4)), Error);
  CHECK_THROWS_AS(stiffness_matrix(ops, Arr::Constant(ops.particles, 1.5)), Error);
}

}  // TEST_SUITE
