// What a run reports: energies, momentum, reactions (Eq. 4 stress summed over a set),
// constraint forces, and the crack tracker of Fig. 3 with Eqs. 11-12.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "engine/diagnostics.hpp"
#include "engine/simulation.hpp"
#include "support.hpp"

using namespace lpm;
using lpm::test::block_body;

namespace {

SimulationOptions elastic_options() {
  SimulationOptions o;
  o.damage = false;
  return o;
}

}  // namespace

TEST_SUITE("diagnostics") {

TEST_CASE("kinetic and strain energy, and momentum, from their definitions") {
  // Energies: K = 1/2 m |v|^2 with m = rho V for every particle; strain = 1/2 u^T K(D) u =
  // -1/2 u . F(u) (lpm-conventions.md). Momentum m sum v. Tolerance: round-off of sums.
  auto rng = lpm::test::seeded_rng(99);
  for (Model model : {Model::PlaneStress, Model::ThreeD}) {
    CAPTURE(to_string(model));
    Body body = model == Model::ThreeD ? block_body(model, lpm::test::steel(), 1e-3, 4, 3, 3)
                                       : block_body(model, lpm::test::steel(), 1e-3, 7, 5, 1, {0, 0, 0}, 0.01);
    const double m = body.material().rho * body.particle_volume();
    Simulation sim(std::move(body), elastic_options());
    const Index n = sim.operators().dofs;
    const Vec v = lpm::test::random_vec(n, rng, -2.0, 3.0);
    const Vec u = lpm::test::random_vec(n, rng, -1e-6, 1e-6);
    sim.set_velocity(v);
    sim.set_displacement(u);
    sim.set_damage(lpm::test::random_arr(sim.particles(), rng, 0.0, 0.9));
    const Energies e = sim.energy();
    CHECK(e.kinetic == doctest::Approx(0.5 * m * v.squaredNorm()).epsilon(1e-13));
    Vec F;
    sim.internal_force(u, F);
    CHECK(e.strain == doctest::Approx(-0.5 * u.dot(F)).epsilon(1e-12));
    CHECK(e.strain > 0.0);
    CHECK(e.external_work == 0.0);
    const auto P = sim.momentum();
    const int d = sim.dim();
    for (int k = 0; k < d; ++k) {
      double sum = 0.0;
      for (Index i = 0; i < sim.particles(); ++i) sum += v[d * i + k];
      CHECK(P[k] == doctest::Approx(m * sum).epsilon(1e-12).scale(m * v.cwiseAbs().sum() * 1e-3));
    }
    if (d == 2) CHECK(P[2] == 0.0);
  }
}

TEST_CASE("reaction: sum over a set of (1 - D) sigma_aa times Dp t, closed form for a uniform strain") {
  // The patch test gives sigma = C eps two layers in; a set of such particles then reacts
  // with sum (1 - D_p) (C eps)_aa Dp t (Eq. 4 and the paper's Sigma_G sigma_xx dA).
  auto rng = lpm::test::seeded_rng(4242);
  const double a = 1e-3, t_h = 0.025;
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), a, 9, 8, 1, {0, 0, 0}, t_h);
  const Lattice lattice = body.lattice();
  // The interior of the column x = 4.5 mm.
  const SetId column = body.lattice().add_set([&](const double* x) {
    return std::abs(x[0] - 4.5 * a) < 0.1 * a && x[1] > 2 * a && x[1] < 6 * a;
  });
  const Material mat = body.material();
  Simulation sim(std::move(body), elastic_options());
  const double exx = 2e-4, eyy = -1e-4, gxy = 1.5e-4;
  Vec u(sim.operators().dofs);
  for (Index i = 0; i < sim.particles(); ++i) {
    const double x = lattice.reference_position()[2 * i], y = lattice.reference_position()[2 * i + 1];
    u[2 * i] = exx * x + 0.5 * gxy * y;
    u[2 * i + 1] = eyy * y + 0.5 * gxy * x;
  }
  sim.set_displacement(u);
  const Arr D = lpm::test::random_arr(sim.particles(), rng, 0.0, 1.0);
  sim.set_damage(D);
  double C[9];
  hooke_matrix(mat, Model::PlaneStress, C);
  const double sxx = C[0] * exx + C[1] * eyy, syy = C[3] * exx + C[4] * eyy;
  double intact = 0.0;
  const auto& members = sim.body().lattice().set(column);
  CHECK(members.size() == 4);
  for (Index p : members) intact += 1 - D[p];
  // Tolerance: the patch test's 1e-10 bound on sigma, summed over 4 particles.
  CHECK(sim.reaction(column, 0) == doctest::Approx(intact * sxx * a * t_h).epsilon(1e-10));
  CHECK(sim.reaction(column, 1) == doctest::Approx(intact * syy * a * t_h).epsilon(1e-10));
  CHECK_THROWS_WITH_AS(sim.reaction(column, 2), doctest::Contains("2"), lpm::Error);
  CHECK_THROWS_WITH_AS(sim.reaction(column + 9, 0), doctest::Contains(std::to_string(column + 9).c_str()), lpm::Error);
}

TEST_CASE("constraint_force is the momentum the velocity conditions put in, step by step") {
  // Internal forces cancel, so with no tractions the momentum change over a step is dt times
  // the sum of the constraint forces. Tolerance: round-off relative to the step's impulse.
  const double a = 1e-3;
  Body body = block_body(Model::PlaneStress, lpm::test::steel(), a, 12, 6);
  const SetId left = body.lattice().add_set([&](const double* x) { return x[0] < a; });
  const SetId right = body.lattice().add_set([&](const double* x) { return x[0] > 11 * a; });
  body.velocity_bc(left, 0, ramp(3.0, 1e-6));  // condition 0: drives
  body.fix(right, 0);                          // condition 1: holds
  Simulation sim(std::move(body), elastic_options());
  double worst = 0.0;
  for (int s = 0; s < 80; ++s) {
    const double P0 = sim.momentum()[0];
    sim.step();
    const double dP = sim.momentum()[0] - P0;
    const double impulse = sim.dt() * (sim.constraint_force(0) + sim.constraint_force(1));
    const double scale = sim.dt() * (std::abs(sim.constraint_force(0)) + std::abs(sim.constraint_force(1)));
    worst = std::max(worst, std::abs(dP - impulse) / scale);
  }
  CHECK(worst < 1e-10);
  // The wave reaches the fixed end after ~11 Dp / c_l, i.e. within 80 steps at dt = 0.8 Dp/c_l.
  CHECK(sim.constraint_force(1) != 0.0);
  CHECK_THROWS_AS(sim.constraint_force(2), lpm::Error);
}

TEST_CASE("crack tracker: the farthest fully damaged particle, path length and speed (Eqs. 11-12)") {
  // Particles on a plane; origin at (0.5, 0). Region excludes particle 9.
  const int dim = 2;
  Vec X(2 * 10);
  for (int i = 0; i < 10; ++i) {
    X[2 * i] = i;
    X[2 * i + 1] = 0.0;
  }
  X[2 * 6] = 5.0;  // particle 6 sits above particle 5
  X[2 * 6 + 1] = 3.0;
  std::vector<Index> region = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  CrackTracker tracker("upper", {0.5, 0.0, 0.0}, region);
  CHECK(tracker.name() == "upper");
  Arr D = Arr::Zero(10);
  tracker.set_time(1.0);
  tracker.update(X, dim, D);
  CHECK_FALSE(tracker.initiated());
  CHECK(tracker.length() == 0.0);
  CHECK(tracker.tip()[0] == 0.5);
  CHECK(std::isnan(tracker.initiation_time()));

  D[3] = 0.95;  // exactly the threshold counts as fully damaged (paper: D >= 0.95)
  D[2] = 0.99;
  tracker.set_time(2.0);
  tracker.update(X, dim, D);
  CHECK(tracker.initiated());
  CHECK(tracker.initiation_time() == 2.0);
  CHECK(tracker.tip()[0] == 3.0);
  CHECK(tracker.length() == doctest::Approx(2.5));  // |r_1 - r_0| with r_0 the origin
  CHECK(tracker.distance() == doctest::Approx(2.5));

  D[5] = 1.0;
  D[7] = 0.94;  // below the threshold
  D[9] = 1.0;   // outside the region
  tracker.set_time(3.0);
  tracker.update(X, dim, D);
  CHECK(tracker.tip()[0] == 5.0);
  CHECK(tracker.length() == doctest::Approx(4.5));

  D[6] = 0.97;  // (5, 3): farther from the origin than (5, 0)
  tracker.set_time(4.0);
  tracker.update(X, dim, D);
  CHECK(tracker.tip()[0] == 5.0);
  CHECK(tracker.tip()[1] == 3.0);
  CHECK(tracker.length() == doctest::Approx(7.5));  // Eq. 12: sum of |r_{n+1} - r_n|
  CHECK(tracker.distance() == doctest::Approx(std::hypot(4.5, 3.0)));
  // Nothing new: the tip stays.
  tracker.update(X, dim, D);
  CHECK(tracker.length() == doctest::Approx(7.5));

  // Eq. 11 over windows: (length change) / (time change) since the previous sample.
  CHECK(tracker.sample_speed(5.0) == doctest::Approx(7.5 / 5.0));
  CHECK(tracker.sample_speed(6.0) == doctest::Approx(0.0));
  D[8] = 1.0;
  tracker.update(X, dim, D);  // (8, 0): distance 7.5 > 5.41; step sqrt(9 + 9)
  CHECK(tracker.length() == doctest::Approx(7.5 + std::sqrt(18.0)));
  CHECK(tracker.sample_speed(8.0) == doctest::Approx(std::sqrt(18.0) / 2.0));
}

TEST_CASE("crack tracking inside a simulation follows a frozen damage field") {
  const double a = 1e-3;
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), a, 12, 5);
  const SetId all = body.lattice().add_set([](const double*) { return true; });
  const Lattice lattice = body.lattice();
  Simulation sim(std::move(body), elastic_options());
  const int id = sim.add_crack_tracker("crack", {0.0, 2.5 * a, 0.0}, all);
  CHECK(sim.crack_tracker_count() == 1);
  Arr D = Arr::Zero(sim.particles());
  for (Index i = 0; i < sim.particles(); ++i) {
    const double x = lattice.reference_position()[2 * i], y = lattice.reference_position()[2 * i + 1];
    if (std::abs(y - 2.5 * a) < 0.1 * a && x < 7 * a) D[i] = 0.96;
  }
  sim.set_damage(D);
  sim.step(3);
  const CrackTracker& t = sim.crack_tracker(id);
  CHECK(t.initiated());
  CHECK(t.tip()[0] == doctest::Approx(6.5 * a));
  CHECK(t.tip()[1] == doctest::Approx(2.5 * a));
  CHECK(t.length() == doctest::Approx(6.5 * a));
  CHECK(t.initiation_time() == doctest::Approx(sim.dt()));  // seen at the end of step 1
}

}  // TEST_SUITE
