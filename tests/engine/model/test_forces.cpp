// Internal forces of Eq. 3 (docs/theory.md §2–3): the force is
// the energy gradient, the stiffness is symmetric and has only rigid zero modes, and the
// net force vanishes for any damage field.
#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "engine/model/forces.hpp"
#include "engine/model/operators.hpp"
#include "../support.hpp"

using namespace lpm;
using lpm::test::block_body;
using lpm::test::with_nu;

namespace {

using Case = lpm::test::NamedBody;

std::vector<Case> cases() {
  const double a = 1e-3;
  Body notched = block_body(Model::PlaneStrain, lpm::test::steel(), a, 6, 6);
  notched.lattice().cut_bonds({3 * a, -a}, {3 * a, 3.2 * a});
  std::vector<Case> out;
  out.push_back({"plane stress nu=0.2 (T<0)",
                 block_body(Model::PlaneStress, lpm::test::concrete(), a, 6, 5, 1, {0.02, 0.01, 0}, 0.01)});
  out.push_back({"plane stress nu=1/3 (T=0)",
                 block_body(Model::PlaneStress, with_nu(lpm::test::steel(), 1.0 / 3.0), a, 5, 5)});
  out.push_back({"plane strain nu=0.3 (T>0), notched", std::move(notched)});
  out.push_back({"3D nu=0.2", block_body(Model::ThreeD, lpm::test::concrete(), a, 3, 3, 4, {0.0, 0.01, 0.0})});
  out.push_back({"3D nu=0.3", block_body(Model::ThreeD, lpm::test::steel(), a, 3, 4, 3)});
  return out;
}

// Eq. 3 and Eq. 2 written out bond by bond, independent of the matrix form. tension_only:
// the damage weakens a bond only while dl > 0 and a particle's volumetric term only while
// S > 0 (SimulationOptions::tension_only_damage).
Vec direct_force(const Lattice& l, const Operators& ops, const Vec& u, const Arr& D,
                 bool tension_only = false) {
  const int d = l.dim();
  const Vec& X = l.reference_position();
  const auto& bonds = l.bonds();
  std::vector<Eigen::VectorXd> n(bonds.size());
  std::vector<double> dl(bonds.size());
  std::vector<double> S(l.count(), 0.0);
  for (size_t b = 0; b < bonds.size(); ++b) {
    Eigen::VectorXd r = X.segment(d * bonds[b].i, d) - X.segment(d * bonds[b].j, d);
    n[b] = r / r.norm();
    dl[b] = 0.5 * n[b].dot(u.segment(d * bonds[b].i, d) - u.segment(d * bonds[b].j, d));
    S[bonds[b].i] += dl[b];
    S[bonds[b].j] += dl[b];
  }
  Vec F = Vec::Zero(d * l.count());
  for (size_t b = 0; b < bonds.size(); ++b) {
    const int i = bonds[b].i, j = bonds[b].j;
    const double Dij = tension_only && dl[b] <= 0 ? 0.0 : 0.5 * (D[i] + D[j]);
    const double Di = tension_only && S[i] <= 0 ? 0.0 : D[i];
    const double Dj = tension_only && S[j] <= 0 ? 0.0 : D[j];
    const double f = -(1 - Dij) * ops.k[b] * dl[b] - 0.5 * ops.T * ((1 - Di) * S[i] + (1 - Dj) * S[j]);
    F.segment(d * i, d) += f * n[b];
    F.segment(d * j, d) -= f * n[b];  // n_JI = -n_IJ
  }
  return F;
}

double direct_energy(const Lattice& l, const Operators& ops, const Vec& u, const Arr& D,
                     bool tension_only = false) {
  const int d = l.dim();
  const Vec& X = l.reference_position();
  std::vector<double> S(l.count(), 0.0);
  double W = 0.0;
  for (size_t b = 0; b < l.bonds().size(); ++b) {
    const Bond& bond = l.bonds()[b];
    Eigen::VectorXd r = X.segment(d * bond.i, d) - X.segment(d * bond.j, d);
    const double dl = 0.5 * (r / r.norm()).dot(u.segment(d * bond.i, d) - u.segment(d * bond.j, d));
    const double Db = tension_only && dl <= 0 ? 0.0 : 0.5 * (D[bond.i] + D[bond.j]);
    W += ops.k[b] * (1 - Db) * dl * dl;
    S[bond.i] += dl;
    S[bond.j] += dl;
  }
  for (Index i = 0; i < l.count(); ++i)
    W += 0.5 * ops.T * (1 - (tension_only && S[i] <= 0 ? 0.0 : D[i])) * S[i] * S[i];
  return W;
}

// dW/du by central differences of step h: the force should be its negative.
Vec energy_gradient(InternalForce& force, const Vec& u, double h) {
  Vec grad(u.size()), up = u, um = u;
  for (Index k = 0; k < u.size(); ++k) {
    up[k] = u[k] + h;
    um[k] = u[k] - h;
    grad[k] = (force.strain_energy(up) - force.strain_energy(um)) / (2 * h);
    up[k] = um[k] = u[k];
  }
  return grad;
}

// Every test runs on every case; CAPTURE names the case of a failing check.
template <class Check>
void for_each_case(Check&& check) {
  for (auto& c : cases()) {
    CAPTURE(c.name);
    Operators ops = assemble_operators(c.body);
    check(c, ops);
  }
}

}  // namespace

TEST_SUITE("forces") {

TEST_CASE("the matrix-form force equals Eq. 3 written bond by bond, with and without damage") {
  auto rng = lpm::test::seeded_rng(101);
  for_each_case([&](Case& c, const Operators& ops) {
    InternalForce force(ops);
    CHECK(force.nonlocal() == (ops.T != 0.0));
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-6, 1e-6);
    for (bool damaged : {false, true}) {
      const Arr D = damaged ? lpm::test::random_arr(ops.particles, rng, 0.0, 1.0) : Arr::Zero(ops.particles);
      force.set_damage(D);
      Vec F(ops.dofs);
      force.compute(u, F);
      // Tolerance: sums of ~20 terms per particle of similar size, in another order.
      CHECK(lpm::test::rel_diff(F, direct_force(c.body.lattice(), ops, u, D)) < 1e-12);
      CHECK(lpm::test::rel_diff(force.elongation(), ops.B * u) < 1e-14);
      CHECK(force.strain_energy(u) ==
            doctest::Approx(direct_energy(c.body.lattice(), ops, u, D)).epsilon(1e-12));
      // 1/2 u^T K u = -1/2 u . F (docs/theory.md §2).
      CHECK(force.strain_energy(u) == doctest::Approx(-0.5 * u.dot(F)).epsilon(1e-12));
    }
  });
}

TEST_CASE("update_damage at the changed particles equals set_damage of the whole field, bit for bit") {
  // The step updates k (1 - D_b) only for the bonds of particles whose damage changed; the
  // force must not depend on which of the two paths set the damage. Exact: both form
  // D_I + D_J in the order of C^T's row.
  auto rng = lpm::test::seeded_rng(202);
  for_each_case([&](Case&, const Operators& ops) {
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-6, 1e-6);
    InternalForce full(ops), incremental(ops);
    Arr D = Arr::Zero(ops.particles);
    std::uniform_int_distribution<Index> pick(0, ops.particles - 1);
    for (int round = 0; round < 3; ++round) {  // from undamaged, then twice more
      std::vector<Index> changed;
      for (int k = 0; k < 4; ++k) {
        const Index I = pick(rng);
        D[I] = std::min(1.0, D[I] + lpm::test::random_arr(1, rng, 0.1, 0.9)[0]);
        changed.push_back(I);
      }
      full.set_damage(D);
      incremental.update_damage(D, changed.data(), static_cast<Index>(changed.size()));
      CHECK(incremental.damaged() == full.damaged());
      Vec F1(ops.dofs), F2(ops.dofs);
      full.compute(u, F1);
      incremental.compute(u, F2);
      CHECK((F1 - F2).cwiseAbs().maxCoeff() == 0.0);
      CHECK(incremental.strain_energy(u) == full.strain_energy(u));
    }
  });
}

TEST_CASE("F = -dW/du by central differences, undamaged and for frozen random damage") {
  // W is quadratic in u, so the central difference has no truncation error: only round-off
  // ~ eps_mach * W / h ~ eps_mach * n_bonds * |F| |u| / h, i.e. ~1e-13 |F| for h = |u|.
  auto rng = lpm::test::seeded_rng(202);
  for_each_case([&](Case&, const Operators& ops) {
    InternalForce force(ops);
    const double U = 1e-6;
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -U, U);
    for (bool damaged : {false, true}) {
      CAPTURE(damaged);
      const Arr D = damaged ? lpm::test::random_arr(ops.particles, rng, 0.0, 0.99) : Arr::Zero(ops.particles);
      force.set_damage(D);
      CHECK(force.damaged() == damaged);
      Vec F(ops.dofs);
      force.compute(u, F);
      CHECK(lpm::test::rel_diff(-energy_gradient(force, u, U), F) < 1e-9);
    }
  });
}

TEST_CASE("tension-only damage: Eq. 3 bond by bond, and F = -dW/du of its energy") {
  // W = sum k (1 - D_b [dl > 0]) dl^2 + T/2 sum (1 - D [S > 0]) S^2 is continuous with a
  // continuous gradient (each switch multiplies a term that vanishes there), so the force is
  // its gradient. A central difference of step h is exact unless a dl or S lies within h of
  // zero; h = 1e-4 |u| makes that rare for ~100 bonds, and the round-off is then
  // ~ eps_mach * n_bonds * |u| / h ~ 1e-10 |F|.
  auto rng = lpm::test::seeded_rng(303);
  for_each_case([&](Case& c, const Operators& ops) {
    InternalForce force(ops);
    force.set_tension_only(true);
    const double U = 1e-6;
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -U, U);
    const Arr D = lpm::test::random_arr(ops.particles, rng, 0.0, 0.99);
    force.set_damage(D);
    Vec F(ops.dofs);
    force.compute(u, F);
    CHECK(lpm::test::rel_diff(F, direct_force(c.body.lattice(), ops, u, D, true)) < 1e-12);
    CHECK(force.strain_energy(u) ==
          doctest::Approx(direct_energy(c.body.lattice(), ops, u, D, true)).epsilon(1e-12));
    // It differs from damage on every bond: some random bonds are compressed.
    CHECK(lpm::test::rel_diff(F, direct_force(c.body.lattice(), ops, u, D, false)) > 1e-3);
    CHECK(lpm::test::rel_diff(-energy_gradient(force, u, 1e-4 * U), F) < 1e-7);
  });
}

TEST_CASE("tension-only damage: a stretched body feels all the damage, a compressed one none") {
  // Uniform expansion u = eps x elongates every bond (dl > 0, S > 0): the force is that of
  // damage on every bond. Uniform contraction compresses every bond: the damaged body
  // answers with the undamaged force. Tolerance: the same terms, evaluated by differently
  // vectorised expressions (round-off of a few ulps).
  auto rng = lpm::test::seeded_rng(404);
  for_each_case([&](Case& c, const Operators& ops) {
    const Vec& X = c.body.lattice().reference_position();
    const Arr D = lpm::test::random_arr(ops.particles, rng, 0.0, 0.9);
    for (double eps : {1e-4, -1e-4}) {
      CAPTURE(eps);
      const Vec u = eps * X;
      InternalForce tension(ops), all(ops), intact(ops);
      tension.set_tension_only(true);
      tension.set_damage(D);
      all.set_damage(D);
      Vec Ft(ops.dofs), Fa(ops.dofs), F0(ops.dofs);
      tension.compute(u, Ft);
      all.compute(u, Fa);
      intact.compute(u, F0);
      if (eps > 0) {
        CHECK(lpm::test::rel_diff(Ft, Fa) < 1e-14);
        CHECK(tension.strain_energy(u) == doctest::Approx(all.strain_energy(u)).epsilon(1e-14));
        CHECK(lpm::test::rel_diff(Ft, F0) > 1e-3);
      } else {
        CHECK(lpm::test::rel_diff(Ft, F0) < 1e-14);
        CHECK(tension.strain_energy(u) == doctest::Approx(intact.strain_energy(u)).epsilon(1e-14));
      }
    }
  });
}

TEST_CASE("K(D) is symmetric and positive semidefinite with only rigid zero modes") {
  // docs/theory.md §3: K(D) symmetric for every damage field, PSD in every case tried, with
  // 3 (2D) or 6 (3D) zero modes. Eigenvalues of a dense K: zero modes are |lambda| below
  // 1e-10 lambda_max (round-off of K is ~1e-15 lambda_max; the smallest elastic mode of these
  // few-cell bodies is > 1e-3 lambda_max).
  auto rng = lpm::test::seeded_rng(303);
  for_each_case([&](Case&, const Operators& ops) {
    InternalForce force(ops);
    for (bool damaged : {false, true}) {
      CAPTURE(damaged);
      force.set_damage(damaged ? lpm::test::random_arr(ops.particles, rng, 0.0, 0.9) : Arr::Zero(ops.particles));
      const Eigen::MatrixXd K =
          lpm::test::dense_stiffness(ops.dofs, [&](const Vec& e, Vec& F) { force.compute(e, F); });
      const double scale = K.cwiseAbs().maxCoeff();
      CHECK((K - K.transpose()).cwiseAbs().maxCoeff() <= 1e-14 * scale);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (K + K.transpose()), Eigen::EigenvaluesOnly);
      const Vec& lambda = eig.eigenvalues();
      const double lmax = lambda.maxCoeff();
      CHECK(lambda.minCoeff() >= -1e-12 * lmax);
      int zero = 0;
      for (Index k = 0; k < lambda.size(); ++k) zero += std::abs(lambda[k]) < 1e-10 * lmax;
      CHECK(zero == (ops.dim == 2 ? 3 : 6));
    }
  });
}

TEST_CASE("the net internal force vanishes for random damage fields") {
  // Eq. 3 is antisymmetric in I, J (f_IJ = f_JI, n_JI = -n_IJ), so sum F = 0 exactly in
  // exact arithmetic; in floating point to ~eps_mach * sum |F_I|.
  auto rng = lpm::test::seeded_rng(404);
  for_each_case([&](Case&, const Operators& ops) {
    InternalForce force(ops);
    for (int trial = 0; trial < 5; ++trial) {
      force.set_damage(lpm::test::random_arr(ops.particles, rng, 0.0, 1.0));
      const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-5, 1e-5);
      Vec F(ops.dofs);
      force.compute(u, F);
      for (int k = 0; k < ops.dim; ++k) {
        double net = 0.0, scale = 0.0;
        for (Index i = 0; i < ops.particles; ++i) {
          net += F[ops.dim * i + k];
          scale += std::abs(F[ops.dim * i + k]);
        }
        CHECK(std::abs(net) <= 1e-13 * scale);
      }
    }
  });
}

TEST_CASE("rigid translations and linearised rotations give no force, at every particle") {
  auto rng = lpm::test::seeded_rng(505);
  for_each_case([&](Case& c, const Operators& ops) {
    const Lattice& l = c.body.lattice();
    InternalForce force(ops);
    const int d = ops.dim;
    force.set_damage(lpm::test::random_arr(ops.particles, rng, 0.0, 0.9));
    const Vec& X = l.reference_position();
    const double theta = 1e-3;
    Vec translation(ops.dofs), rotation(ops.dofs), stretch(ops.dofs);
    const Vec c0 = lpm::test::random_vec(d, rng, -1e-3, 1e-3);
    Eigen::Vector3d omega = theta * Eigen::Vector3d(lpm::test::random_vec(3, rng, -1.0, 1.0)).normalized();
    if (d == 2) omega = Eigen::Vector3d(0, 0, theta);
    for (Index i = 0; i < ops.particles; ++i) {
      double x[3] = {0.0, 0.0, 0.0};
      for (int k = 0; k < d; ++k) x[k] = X[d * i + k];
      // u = omega x X, the linearised rotation.
      const double r[3] = {omega[1] * x[2] - omega[2] * x[1], omega[2] * x[0] - omega[0] * x[2],
                           omega[0] * x[1] - omega[1] * x[0]};
      for (int k = 0; k < d; ++k) {
        translation[d * i + k] = c0[k];
        rotation[d * i + k] = r[k];
        stretch[d * i + k] = theta * x[k];  // a strain of the same size
      }
    }
    Vec F(ops.dofs), F_ref(ops.dofs);
    force.compute(stretch, F_ref);
    const double scale = lpm::test::max_abs(F_ref);
    REQUIRE(scale > 0.0);
    force.compute(translation, F);
    // Tolerance: n.(c - c) is summed term by term in B u, leaving ~eps_mach |c| = 2e-19 m
    // against the strain's dl ~ theta Dp / 2 = 5e-7 m: ~1e-13.
    CHECK(lpm::test::max_abs(F) <= 1e-12 * scale);
    force.compute(rotation, F);
    // Tolerance: u ~ theta |X| with |X| up to ~0.02 m = 20 Dp; dl cancels to round-off
    // ~ eps_mach * 20 of the strain's dl.
    CHECK(lpm::test::max_abs(F) <= 1e-12 * scale);
  });
}

TEST_CASE("full damage removes every force") {
  for_each_case([&](Case&, const Operators& ops) {
    InternalForce force(ops);
    force.set_damage(Arr::Ones(ops.particles));
    auto rng = lpm::test::seeded_rng(606);
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-5, 1e-5);
    Vec F(ops.dofs);
    force.compute(u, F);
    CHECK(lpm::test::max_abs(F) == 0.0);  // every term carries a factor 1 - 1 = 0
    CHECK(force.strain_energy(u) == 0.0);
  });
}

TEST_CASE("undamaged bond forces ignore the damage field") {
  // Eq. 18 uses f at D = 0.
  auto rng = lpm::test::seeded_rng(707);
  for_each_case([&](Case&, const Operators& ops) {
    InternalForce force(ops);
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-6, 1e-6);
    Vec f_intact(ops.bonds), f_damaged(ops.bonds);
    force.undamaged_bond_forces(u, f_intact);
    force.set_damage(lpm::test::random_arr(ops.particles, rng, 0.0, 1.0));
    force.undamaged_bond_forces(u, f_damaged);
    CHECK(lpm::test::max_abs(f_intact - f_damaged) == 0.0);
    // And F = 2 B^T f0 at D = 0 is the undamaged force.
    InternalForce intact(ops);
    Vec F(ops.dofs);
    intact.compute(u, F);
    CHECK(lpm::test::rel_diff(Vec(2.0 * (ops.Bt * f_intact)), F) < 1e-13);
  });
}

TEST_CASE("f0 takes k by bond direction only where every bond's k is its direction's") {
  // Table 1 gives k by neighbour kind, so InternalForce reads it by the bond's code in the
  // undamaged passes; f0 must be -k_b dl_b - T/2 (S_i + S_j) of each bond's own k_b (Eq. 3
  // at D = 0), bit for bit, and a body whose k is edited bond by bond keeps k itself.
  auto rng = lpm::test::seeded_rng(919);
  for_each_case([&](Case&, Operators& ops) {
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-6, 1e-6);
    for (int edited : {0, 1, 2}) {
      CAPTURE(edited);
      if (edited == 1) ops.k[ops.bonds / 2] *= 1.5;  // no longer its direction's
      if (edited == 2) ops.k = -ops.k;               // negative and still not by direction
      InternalForce force(ops);
      Vec f0(ops.bonds);
      force.undamaged_bond_forces(u, f0);
      const Vec& dl = force.elongation();
      const Vec& S = force.nonlocal_sum();
      const int* ends = ops.Ct.innerIndexPtr();
      Index differ = 0;
      for (Index b = 0; b < ops.bonds; ++b) {
        const double t =
            ops.T == 0.0 ? 0.0 : 0.5 * ops.T * (0.0 + S[ends[2 * b]] + S[ends[2 * b + 1]]);
        differ += f0[b] != (ops.T == 0.0 ? -ops.k[b] * dl[b] : std::fma(-ops.k[b], dl[b], -t));
      }
      CHECK(differ == 0);
    }
  });
}

}  // TEST_SUITE
