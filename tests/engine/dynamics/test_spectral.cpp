// Spectral analysis of the model in matrix form (spectral.hpp, modal.hpp): the largest
// eigenvalue of M^-1 K behind stable_dt (docs/theory.md §6: dt_crit = 2 / omega_max), the
// lowest modes of a free body (3 zero modes in 2D, 6 in 3D) and the smallest eigenvalue of
// K(D) away from the rigid-body null space. The CHOLMOD shift-invert path is checked against
// the dense solver on lattices small enough for both.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "../support.hpp"
#include "engine/core/interrupt.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/dynamics/spectral.hpp"
#include "engine/matrix/modal.hpp"
#include "engine/matrix/stiffness.hpp"

using namespace lpm;
using lpm::test::block_body;

namespace {

constexpr double eps = std::numeric_limits<double>::epsilon();


ModalOptions dense_solver() {
  ModalOptions o;
  o.dense_limit = std::numeric_limits<Index>::max();
  return o;
}
ModalOptions sparse_solver() {
  ModalOptions o;
  o.dense_limit = 0;  // shift-invert Lanczos with CHOLMOD even on a small lattice
  return o;
}

double dense_largest(const SpMat& K, double mass) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(K) / mass, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

// Particles of a full block whose cell indices all lie in [lo, hi]: a cube of damage.
Arr block_damage(const Lattice& lattice, int lo, int hi, double value) {
  Arr D = Arr::Zero(lattice.count());
  for (Index p = 0; p < lattice.count(); ++p) {
    bool inside = true;
    for (int a = 0; a < lattice.dim(); ++a) {
      const int c = lpm::test::cell_of(lattice, p, a);
      inside = inside && c >= lo && c <= hi;
    }
    if (inside) D[p] = value;
  }
  return D;
}

struct FreeBody {
  std::string name;
  Body body;
};
std::vector<FreeBody> free_bodies() {
  std::vector<FreeBody> out;
  out.push_back({"plane stress nu=0.2", block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 9, 7)});
  out.push_back({"plane strain nu=0.3", block_body(Model::PlaneStrain, lpm::test::steel(), 1e-3, 8, 8)});
  out.push_back({"3D nu=0.2", block_body(Model::ThreeD, lpm::test::concrete(), 1e-3, 5, 4, 4)});
  return out;
}

}  // namespace

TEST_SUITE("spectral") {

TEST_CASE("stable_dt is within 1% of 2 / omega_max from a dense eigensolver, notched and damaged") {
  // docs/theory.md §6: dt_crit = 2 / omega_max, omega_max^2 the largest eigenvalue of
  // M^-1 K. 1% is the requirement; on a few hundred dofs 80 Lanczos steps are converged far
  // below it (the ~1e-6 difference is shown by the message).
  auto rng = lpm::test::seeded_rng(4242);
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 14, 10);
  body.lattice().cut_bonds({7e-3, -1e-3}, {7e-3, 5.2e-3});
  Simulation sim(std::move(body), lpm::test::elastic_options());
  const Arr D = lpm::test::random_arr(sim.particles(), rng, 0.0, 1.0);
  sim.set_damage(D);
  const double lambda = dense_largest(stiffness_matrix(sim.operators(), D), sim.operators().mass);
  const double exact = 2.0 / std::sqrt(lambda);
  const double dt = sim.stable_dt();
  MESSAGE("stable_dt " << dt << " s, dense 2/omega_max " << exact << " s, relative " << dt / exact - 1);
  CHECK(dt == doctest::Approx(exact).epsilon(0.01));
}

TEST_CASE("damage_proof_dt: no damage field has a smaller stable limit (dense eigensolver)") {
  // docs/theory.md §6: K(D) <= K(0) for T >= 0 and K(D) <= 2 B^T diag(k) B for T < 0
  // (Loewner order), so 2 / omega_max(D) >= damage_proof_dt for every D. Checked on random
  // and block damage fields with the dense eigensolver. For T > 0 the tolerance 1e-3 is the
  // Lanczos error of damage_proof_dt (see the tests below); for T <= 0 it is the bound of
  // local_stiffness_bound (next test), which holds to its round-off margin. On these small
  // bodies that bound sits 2.5-10% below the undamaged limit (the message): their top modes
  // are short of the infinite lattice's, to which the bound is exact; on bodies of a
  // simulation's size the difference is 1e-4-2e-3 (the test after next).
  auto rng = lpm::test::seeded_rng(5151);
  std::vector<FreeBody> cases;
  cases.push_back({"plane stress nu=0.2 (T<0)", block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 9, 7)});
  cases.push_back({"plane stress nu=-0.5 (T<0)", block_body(Model::PlaneStress, lpm::test::with_nu(lpm::test::concrete(), -0.5), 1e-3, 8, 8)});
  cases.push_back({"plane stress nu=1/3 (T=0)", block_body(Model::PlaneStress, lpm::test::with_nu(lpm::test::steel(), 1.0 / 3.0), 1e-3, 8, 7)});
  cases.push_back({"plane strain nu=0.3 (T>0)", block_body(Model::PlaneStrain, lpm::test::steel(), 1e-3, 8, 8)});
  cases.push_back({"3D nu=0.2 (T<0)", block_body(Model::ThreeD, lpm::test::concrete(), 1e-3, 5, 4, 4)});
  cases.push_back({"3D nu=0.3 (T>0)", block_body(Model::ThreeD, lpm::test::steel(), 1e-3, 4, 4, 4)});
  for (auto& c : cases) {
    CAPTURE(c.name);
    const Operators ops = assemble_operators(c.body);
    const double proof = damage_proof_dt(ops);
    const auto exact = [&](const Arr& D) {
      return 2.0 / std::sqrt(dense_largest(stiffness_matrix(ops, D), ops.mass));
    };
    const double undamaged = exact(Arr::Zero(ops.particles));
    double lowest = undamaged;
    std::vector<Arr> fields;
    for (int k = 0; k < 6; ++k) fields.push_back(lpm::test::random_arr(ops.particles, rng, 0.0, 1.0));
    for (double v : {0.5, 0.9, 1.0}) fields.push_back(block_damage(c.body.lattice(), 1, 3, v));
    for (const Arr& D : fields) {
      const double dt = exact(D);
      lowest = std::min(lowest, dt);
      CHECK(dt >= proof * (1 - (ops.T > 0 ? 1e-3 : 1e-12)));
    }
    MESSAGE(c.name << ": undamaged " << undamaged << " s, lowest over the fields " << lowest
                   << " s, damage_proof_dt " << proof << " s");
    CHECK(proof <= undamaged * (1 + 1e-3));
    if (ops.T > 0) CHECK(proof == doctest::Approx(undamaged).epsilon(1e-3));
  }
}

TEST_CASE(
    "local_stiffness_bound: above lambda_max of 2 B^T diag(k) B on every body, the infinite "
    "lattice's lambda_max") {
  // docs/theory.md §6: u^T 2 B^T diag(k) B u = sum_b k_b/2 (n_b.(u_i - u_j))^2 <= sum_I u_I^T A_I
  // u_I, A_I = sum over I's bonds of k_b n_b n_b^T, so lambda_max <= max_I (largest Gershgorin row
  // of A_I) / m: a bound, checked against the dense eigensolver on bodies with free edges, a
  // cut and removed particles (1e-12: the bound's own round-off margin). It is also the
  // infinite lattice's lambda_max, max over q of the largest eigenvalue of the Bloch matrix
  // D(q) = sum over the lattice directions d of k_d (1 - cos q.d) n_d n_d^T / m (plane waves
  // u_I = e exp(i q.X_I)), taken here on a grid of q that holds the maximiser (pi, 0[, 0]):
  // the two agree to the bound's margin (1e-12, above) and round-off, so no bound that holds
  // for every body can be lower. The dense lambda_max of these small bodies lies 6-21% below
  // (the message): their top modes are short of the infinite lattice's.
  std::vector<FreeBody> cases;
  cases.push_back({"plane stress nu=0.2, cut",
                   block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 9, 7)});
  cases.back().body.lattice().cut_bonds({4.5e-3, -1e-3}, {4.5e-3, 3.2e-3});
  cases.push_back({"plane stress nu=-0.5, hole",
                   block_body(Model::PlaneStress, lpm::test::with_nu(lpm::test::concrete(), -0.5),
                              1e-3, 8, 8)});
  cases.back().body.lattice().remove_particles(
      [](const double* x) { return std::hypot(x[0] - 4e-3, x[1] - 4e-3) < 1.6e-3; });
  cases.push_back(
      {"plane strain nu=0.2", block_body(Model::PlaneStrain, lpm::test::concrete(), 1e-3, 7, 6)});
  cases.push_back({"3D nu=0.2, corner removed",
                   block_body(Model::ThreeD, lpm::test::concrete(), 1e-3, 5, 4, 4)});
  cases.back().body.lattice().remove_particles(
      [](const double* x) { return x[0] < 2e-3 && x[1] < 2e-3; });
  cases.push_back(
      {"3D nu=0.1",
       block_body(Model::ThreeD, lpm::test::with_nu(lpm::test::steel(), 0.1), 1e-3, 4, 4, 4)});
  // Chains along a face diagonal (every other particle removed): no particle is complete, and
  // A_I = 2 k2 n n^T, whose diagonal alone (k2) would bound nothing: lambda_max of the chain
  // is close to 2 k2 / m, which only the off-diagonal part of the row sum reaches.
  const std::size_t chains = cases.size();
  cases.push_back({"plane stress chain along (1, 1)",
                   block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 12, 12)});
  cases.back().body.lattice().remove_particles(
      [](const double* x) { return std::abs(x[0] - x[1]) > 0.5e-3; });
  cases.push_back({"3D chain along (0, 1, 1)",
                   block_body(Model::ThreeD, lpm::test::concrete(), 1e-3, 2, 12, 12)});
  cases.back().body.lattice().remove_particles(
      [](const double* x) { return x[0] > 1e-3 || std::abs(x[1] - x[2]) > 0.5e-3; });
  for (std::size_t ci = 0; ci < cases.size(); ++ci) {
    auto& c = cases[ci];
    CAPTURE(c.name);
    const Operators ops = assemble_operators(c.body);
    Operators local = ops;
    local.T = 0.0;  // the local part alone
    const double bound = local_stiffness_bound(ops);
    const double exact = dense_largest(stiffness_matrix(local), ops.mass);
    CHECK(exact <= bound * (1 + 1e-12));
    if (ci >= chains) {
      const BondStiffness st =
          bond_stiffness(c.body.material(), c.body.model(), c.body.spacing(), c.body.thickness());
      MESSAGE(c.name << ": bound " << bound << " = 2 k2 / m " << 2 * st.k2 / ops.mass
                     << ", dense lambda_max " << exact);
      CHECK(bound == doctest::Approx(2 * st.k2 / ops.mass).epsilon(1e-11));
      CHECK(exact > 0.9 * bound);  // so the diagonal alone, k2 / m, would lie below it
      continue;
    }
    // The Bloch matrix's largest eigenvalue over a q grid (step pi/20 in [0, pi]^dim, by
    // symmetry; the maximiser sits on it).
    const BondStiffness st =
        bond_stiffness(c.body.material(), c.body.model(), c.body.spacing(), c.body.thickness());
    const int dim = ops.dim;
    double bloch = 0.0;
    const int steps = 20, cells = dim == 2 ? (steps + 1) * (steps + 1)
                                           : (steps + 1) * (steps + 1) * (steps + 1);
    for (int g = 0; g < cells; ++g) {
      const double q[3] = {M_PI * (g % (steps + 1)) / steps,
                           M_PI * ((g / (steps + 1)) % (steps + 1)) / steps,
                           dim == 3 ? M_PI * (g / ((steps + 1) * (steps + 1))) / steps : 0.0};
      Eigen::Matrix3d Dq = Eigen::Matrix3d::Zero();
      for (const LatticeDirection& d : lattice_directions(dim)) {
        Eigen::Vector3d n(d.d[0], d.d[1], d.d[2]);
        const double qd = q[0] * d.d[0] + q[1] * d.d[1] + q[2] * d.d[2];
        Dq += (d.kind == 0 ? st.k1 : st.k2) * (1.0 - std::cos(qd)) * (n / n.norm()) *
              (n / n.norm()).transpose();
      }
      bloch = std::max(
          bloch,
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Dq).eigenvalues().maxCoeff() / ops.mass);
    }
    MESSAGE(c.name << ": bound " << bound << ", dense lambda_max " << exact << " ("
                   << 1 - exact / bound << " below), Bloch " << bloch);
    CHECK(bloch <= bound);
    CHECK(bloch >= bound * (1 - 2e-12));
    CHECK(damage_proof_dt_bound(ops) == doctest::Approx(2.0 / std::sqrt(bound)).epsilon(1e-15));
  }
}

TEST_CASE(
    "damage_proof_dt for T <= 0 is the bound; on large bodies within 3e-3 of the Lanczos limit") {
  // The bound is the infinite lattice's lambda_max (previous test); a free body's top modes
  // lie below it by a finite-size gap that closes as the body grows (lambda ~ lambda_inf -
  // O(1/n^2)). Measured (the message): the bound's dt is 1.1e-4 (steel plate 120 x 120),
  // 7e-5 (concrete 200 x 100) and 2.3e-3 (concrete cube 30^3) under the 400-step Lanczos
  // limit, shorter: the safe side; the check allows 3e-3. It cannot lie above: Ritz values
  // lie below lambda_max, so the Lanczos dt is at or above the true limit, and the bound's at or
  // below it (1e-12: the bound's round-off margin).
  std::vector<FreeBody> cases;
  cases.push_back({"plane stress steel 120 x 120",
                   block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 120, 120)});
  cases.push_back({"plane stress concrete 200 x 100",
                   block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 200, 100)});
  cases.push_back(
      {"3D concrete 30^3", block_body(Model::ThreeD, lpm::test::concrete(), 1e-3, 30, 30, 30)});
  for (auto& c : cases) {
    CAPTURE(c.name);
    const Operators ops = assemble_operators(c.body);
    REQUIRE(ops.T <= 0);
    const double bound = damage_proof_dt(ops),
                 lanczos = damage_proof_dt_lanczos(ops, 400, nullptr, false);
    MESSAGE(c.name << ": bound's dt " << bound << " s, 400 Lanczos steps " << lanczos << " s, "
                   << 1 - bound / lanczos << " below");
    CHECK(bound == damage_proof_dt_bound(ops));
    CHECK(bound <= lanczos * (1 + 1e-12));
    CHECK(bound >= lanczos * (1 - 3e-3));
  }
}

TEST_CASE("Lanczos stops at an interrupt request, and refuses an overflowing operator") {
  // Ctrl-C during set-up (the stable step of a body of 10^6 particles takes seconds): the
  // iteration polls the request at every product. An operator whose Rayleigh quotient
  // overflows gave a stable step of NaN; it is refused, naming the inputs.
  const auto identity = [](const Vec& x, Vec& y) { y = x; };
  set_interrupt_requested(true);
  CHECK_THROWS_WITH_AS(largest_eigenvalue(identity, 10, 8),
                       doctest::Contains("interrupted during the Lanczos estimate"), Interrupted);
  set_interrupt_requested(false);
  CHECK(largest_eigenvalue(identity, 10, 8) == doctest::Approx(1.0));
  const auto huge = [](const Vec& x, Vec& y) { y = 1e308 * x; y *= 10.0; };
  CHECK_THROWS_WITH_AS(largest_eigenvalue(huge, 10, 8), doctest::Contains("overflowed"), Error);
}

TEST_CASE("plain Lanczos on a large lattice: error in lambda_max at least 1/k^2, < 1e-3 at k = 80") {
  // Lanczos on the dense top of a lattice spectrum converges like a Chebyshev polynomial on a
  // continuous spectrum: the Ritz value's relative error falls as 1/k^2 in the number k of
  // steps, independent of the lattice size (measured: 3.6e-3, 9.4e-4, 2.4e-4 for k = 20, 40,
  // 80 on both 200^2 and 1000^2 lattices). So the 80 steps of stable_dt leave ~2e-4 in
  // lambda_max, ~1e-4 in dt: plain Lanczos is accurate enough. Reference: 500 steps, whose
  // own error (~(80/500)^2 e80 < 1e-5) is negligible here.
  Simulation sim(block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 80, 80), lpm::test::elastic_options());
  const SpMat K = stiffness_matrix(sim.operators());
  const double m = sim.operators().mass;
  const auto apply = [&](const Vec& x, Vec& y) { y = K * x / m; };
  const Index n = sim.operators().dofs;
  const double ref = largest_eigenvalue(apply, n, 500);
  const double e40 = 1.0 - largest_eigenvalue(apply, n, 40) / ref;
  const double e80 = 1.0 - largest_eigenvalue(apply, n, 80) / ref;
  MESSAGE("relative error of lambda_max: 40 steps " << e40 << ", 80 steps " << e80);
  CHECK(e80 > 0);          // Ritz values approach from below
  CHECK(e80 < 1e-3);  // 4x the 2.4e-4 measured on the large lattices (seeds within 20%)
  // At least second order (ratio 4 on large lattices; faster on this smaller one, whose
  // discrete top of the spectrum the 80-step polynomial starts to resolve).
  CHECK(e40 / e80 > 3.0);
  // stable_dt runs the same iteration on the force path: within half the error of lambda.
  CHECK(sim.stable_dt() == doctest::Approx(2.0 / std::sqrt(ref)).epsilon(1e-3));
}

TEST_CASE("damage_proof_dt's extrapolated Lanczos: 24 steps as accurate as 40 plain ones") {
  // largest_eigenvalue_extrapolated (spectral.hpp): the 1/k^2 law of the previous test lets
  // the Ritz values after 6, 12 and 24 steps be extrapolated. Measured on these bodies
  // (reference: 400 plain steps, converged far below the differences): on the large lattice
  // the extrapolated error is ~2e-4 where 40 plain steps leave ~1e-3; on the small ones, whose
  // discrete spectra converge faster than 1/k^2, it overshoots by <= 1e-3 (lambda too large:
  // a step shorter by half that, the safe side) where 40 plain steps would be converged. The bound 3e-3 on an underestimate is the
  // worst seen over nine bodies of 70 to 10^6 dofs (+2.7e-3, a 40 x 30 plate; 40 plain steps
  // +2.5e-3 there): 1.5e-3 in dt, inside the default's 0.95 fraction (docs/theory.md §6).
  std::vector<FreeBody> cases;
  cases.push_back({"plane stress 120 x 120", block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 120, 120)});
  cases.push_back({"plane stress 40 x 30", block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 40, 30)});
  cases.push_back({"plane stress 9 x 7", block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 9, 7)});
  cases.push_back({"3D 24^3", block_body(Model::ThreeD, lpm::test::steel(), 1e-3, 24, 24, 24)});
  cases.push_back({"3D nu=0.05 12^3", block_body(Model::ThreeD, lpm::test::with_nu(lpm::test::steel(), 0.05), 1e-3, 12, 12, 12)});
  for (auto& c : cases) {
    CAPTURE(c.name);
    const Operators ops = assemble_operators(c.body);
    const auto lambda = [&](int k, bool extrapolate) {
      return 4.0 / std::pow(damage_proof_dt_lanczos(ops, k, nullptr, extrapolate), 2);
    };
    const double ref = lambda(400, false);
    const double plain40 = 1.0 - lambda(40, false) / ref, ex24 = 1.0 - lambda(24, true) / ref;
    const double plain24 = 1.0 - lambda(24, false) / ref;
    MESSAGE(c.name << ": relative error of lambda_max, 40 plain steps " << plain40 << ", 24 plain "
                   << plain24 << ", 24 extrapolated " << ex24);
    CHECK(ex24 < 3e-3);   // an underestimate (the unsafe side): the worst seen, +2.7e-3, and 10%
    CHECK(ex24 > -1e-3);  // an overshoot costs at most 5e-4 of the step
    // Where 40 plain steps are in the 1/k^2 regime of the previous test (the 120 x 120 plate:
    // ~1e-3), the extrapolation gains over them. (The 40 x 30 concrete plate, T < 0, converges
    // slower than 1/k^2 at first: both leave ~2.5e-3 there.)
    if (c.name == "plane stress 120 x 120") CHECK(std::abs(ex24) < 0.5 * plain40);
  }
  // The default for T > 0 is that extrapolation (the 3D steel cube; T <= 0 takes the bound).
  const Operators ops = assemble_operators(cases[3].body);
  REQUIRE(ops.T > 0);
  CHECK(damage_proof_dt(ops) == damage_proof_dt_lanczos(ops, 24, nullptr, true));
}

TEST_CASE("a free body has 3 (2D) or 6 (3D) zero modes; CHOLMOD shift-invert agrees with dense") {
  for (FreeBody& fb : free_bodies()) {
    CAPTURE(fb.name);
    const Operators ops = assemble_operators(fb.body);
    const SpMat K = stiffness_matrix(ops);
    const Vec mass = mass_vector(ops);
    const int rigid = ops.dim == 2 ? 3 : 6;
    const int count = rigid + 8;
    const double lmax = dense_largest(K, ops.mass);
    const Modes dense = lowest_modes(K, mass, count, dense_solver());
    const Modes sparse = lowest_modes(K, mass, count, sparse_solver());
    CHECK(dense.method == "dense");
    CHECK(sparse.method.find("CHOLMOD") != std::string::npos);
    MESSAGE(fb.name << ": lambda_" << rigid + 1 << " / lambda_max = " << dense.values[rigid] / lmax
                    << ", largest |zero eigenvalue| / lambda_max = "
                    << dense.values.head(rigid).cwiseAbs().maxCoeff() / lmax << ", Lanczos basis "
                    << sparse.steps << ", largest residual dense " << dense.residuals.maxCoeff() << ", CHOLMOD "
                    << sparse.residuals.maxCoeff());
    CHECK(count_zero_modes(dense, lmax) == rigid);
    CHECK(count_zero_modes(sparse, lmax) == rigid);
    // The lowest elastic mode of these ~10-particle-wide bodies sits at ~1e-2 lambda_max, the
    // zeros at round-off (~1e-15): the threshold 1e-9 of count_zero_modes is far from both.
    CHECK(dense.values[rigid] > 1e-3 * lmax);
    for (int i = 0; i < count; ++i) {
      CAPTURE(i);
      // Shift-invert pairs converge to |A y - mu y| <= 1e-10 mu, so eigenvalue errors are
      // ~1e-10 (lambda + sigma) or less; 1e-9 lambda_max bounds them for all modes here.
      CHECK(std::abs(sparse.values[i] - dense.values[i]) <= 1e-9 * lmax);
      CHECK(dense.residuals[i] < 1e-12);  // dense: round-off
      // Shift-invert pairs carry the round-off of the shifted solves, eps cond(K + sigma M)
      // ~ 1e-10, which the final Rayleigh-Ritz step reduces (modal.cpp); 1e-8 bounds both.
      CHECK(sparse.residuals[i] < 1e-8);
    }
    // M-orthonormal vectors.
    const Eigen::MatrixXd G = sparse.vectors.transpose() * mass.asDiagonal() * sparse.vectors;
    CHECK((G - Eigen::MatrixXd::Identity(count, count)).cwiseAbs().maxCoeff() < 1e-10);
    // The zero modes span the rigid motions: projecting the rigid modes on them loses nothing.
    const Eigen::MatrixXd R = rigid_body_modes(fb.body.lattice().reference_position(), ops.dim);
    const Eigen::MatrixXd Phi = sparse.vectors.leftCols(rigid);  // M-orthonormal: Phi^T M Phi = I
    const Eigen::MatrixXd residual = R - Phi * (Phi.transpose() * mass.asDiagonal() * R);
    CHECK(residual.cwiseAbs().maxCoeff() < 1e-8);
  }
}

TEST_CASE("a particle held only by fully damaged neighbours adds dim zero modes") {
  // Bonds between two D = 1 particles have k (1 - D_b) = 0, and D = 1 removes a particle's
  // non-local term: the centre of a fully damaged 3 x 3 (x 3) block is held by nothing, a
  // free particle with dim translations. Closed form: 3 + 2 zero modes in 2D, 6 + 3 in 3D.
  struct Row {
    Body body;
    int expected;
  };
  std::vector<Row> rows;
  rows.push_back({block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 9, 9), 3 + 2});
  rows.push_back({block_body(Model::ThreeD, lpm::test::concrete(), 1e-3, 6, 6, 6), 6 + 3});
  for (Row& r : rows) {
    const Operators ops = assemble_operators(r.body);
    const Arr D = block_damage(r.body.lattice(), 2, 4, 1.0);
    const SpMat K = stiffness_matrix(ops, D);
    const double lmax = dense_largest(K, ops.mass);
    const Modes modes = lowest_modes(K, mass_vector(ops), r.expected + 3, sparse_solver());
    CHECK(count_zero_modes(modes, lmax) == r.expected);
    CHECK(count_zero_modes(lowest_modes(K, mass_vector(ops), r.expected + 3, dense_solver()), lmax) ==
          r.expected);
    // The same block at D = 0.999 holds the centre: back to the rigid modes alone.
    const SpMat K2 = stiffness_matrix(ops, block_damage(r.body.lattice(), 2, 4, 0.999));
    CHECK(count_zero_modes(lowest_modes(K2, mass_vector(ops), r.expected + 3, sparse_solver()), lmax) ==
          (ops.dim == 2 ? 3 : 6));
  }
}

TEST_CASE("smallest eigenvalue of K(D) without the rigid modes: dense and CHOLMOD agree") {
  auto rng = lpm::test::seeded_rng(99);
  for (FreeBody& fb : free_bodies()) {
    CAPTURE(fb.name);
    const Operators ops = assemble_operators(fb.body);
    const Eigen::MatrixXd R = rigid_body_modes(fb.body.lattice().reference_position(), ops.dim);
    const int rigid = static_cast<int>(R.cols());
    {
      // Undamaged, M = m I: the smallest eigenvalue of K on the complement is m lambda_{r+1}.
      const SpMat K = stiffness_matrix(ops);
      const Modes modes = lowest_modes(K, mass_vector(ops), rigid + 1, dense_solver());
      const StiffnessCheck dense = smallest_stiffness_eigenvalue(K, R, dense_solver());
      const StiffnessCheck sparse = smallest_stiffness_eigenvalue(K, R, sparse_solver());
      CHECK(dense.removed == rigid);
      // Two dense solves of the same spectrum: round-off ~1e-15 of lambda_max, about 1e-13
      // of this lowest eigenvalue (~1e-2 lambda_max).
      CHECK(dense.smallest == doctest::Approx(ops.mass * modes.values[rigid]).epsilon(1e-11));
      // Shift-invert converged to 1e-10 relative in mu = 1 / (lambda + sigma).
      CHECK(sparse.smallest == doctest::Approx(dense.smallest).epsilon(1e-9));
      CHECK(sparse.largest == doctest::Approx(dense.largest).epsilon(1e-3));  // 120 Lanczos steps
      CHECK(dense.positive_semidefinite());
      CHECK(dense.smallest > 0);
    }
    for (int trial = 0; trial < 6; ++trial) {
      // Damage anywhere in [0, 1], exact 0 and 1 included: K(D) stays PSD (docs/theory.md §3:
      // "positive semidefinite in every case tried"; here T < 0 for nu = 0.2 too).
      const Arr D = lpm::test::random_arr(ops.particles, rng, -0.2, 1.2).max(0.0).min(1.0);
      const SpMat K = stiffness_matrix(ops, D);
      const StiffnessCheck dense = smallest_stiffness_eigenvalue(K, R, dense_solver());
      const StiffnessCheck sparse = smallest_stiffness_eigenvalue(K, R, sparse_solver());
      CAPTURE(dense.smallest / dense.largest);
      CHECK(dense.positive_semidefinite());
      CHECK(sparse.positive_semidefinite());
      // Loose particles (zero modes beyond the rigid ones) make smallest ~ 0; both solvers
      // then agree to round-off of lambda_max, otherwise to 1e-9 relative.
      CHECK(std::abs(sparse.smallest - dense.smallest) <=
            1e-9 * std::abs(dense.smallest) + 1e-12 * dense.largest);
    }
  }
}

TEST_CASE("an indefinite matrix is reported with its negative eigenvalue") {
  // K - c I with c = 2 m lambda_{r+1}: the rigid modes stay eigenvectors (at -c), the
  // complement's smallest eigenvalue is m lambda_{r+1} - c = -m lambda_{r+1}. The CHOLMOD path
  // must raise its shift past it (K + sigma I is not positive definite for small sigma).
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 9, 7);
  const Operators ops = assemble_operators(body);
  const SpMat K = stiffness_matrix(ops);
  const Eigen::MatrixXd R = rigid_body_modes(body.lattice().reference_position(), 2);
  const double low = ops.mass * lowest_modes(K, mass_vector(ops), 4, dense_solver()).values[3];
  SpMat I(ops.dofs, ops.dofs);
  I.setIdentity();
  const SpMat shifted = K - 2.0 * low * I;
  for (const ModalOptions& o : {dense_solver(), sparse_solver()}) {
    const StiffnessCheck c = smallest_stiffness_eigenvalue(shifted, R, o);
    CAPTURE(c.method);
    CHECK(c.smallest == doctest::Approx(-low).epsilon(1e-9));
    CHECK_FALSE(c.positive_semidefinite());
  }
  // lowest_modes needs K + sigma M positive definite and says why it is not.
  CHECK_THROWS_WITH_AS(lowest_modes(shifted, mass_vector(ops), 4, sparse_solver()),
                       doctest::Contains("not positive semidefinite"), Error);
}

}  // TEST_SUITE
