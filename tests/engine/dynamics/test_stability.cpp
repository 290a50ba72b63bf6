// Stability stress tests of the time step (Eqs. 13-17 with the damage of Eq. 5):
// long runs near the spectral limit, runs just above it, fully damaged regions, a body
// torn into pieces, isolated particles and a loading ten times the paper's.
//
// Suite "stress" runs in CI (the whole suite in well under 3 minutes on 2 cores); suite
// "stress_long" holds the longer variants, skipped by default so that the plain unit run
// (which excludes only "stress" and "verification") does not pick them up:
//   test_engine --test-suite=stress_long --no-skip
//
// The energy argument used throughout (docs/theory.md §6): for
// x'' = -omega^2 x the predictor-corrector is the map
//   [x, v] -> [(1 - th^2/2) x + dt (1 - th^2/4) v,  -omega^2 dt x + (1 - th^2/2) v],  th = omega dt,
// with determinant 1, which conserves Q = omega^2 x^2 + (1 - th^2/4) v^2 exactly. Summed over
// the modes of M^-1 K: Q = W + K - dt^2/8 v^T K v (W strain, K kinetic energy). Q is conserved
// to round-off for any frozen damage field, and since 1 - th^2/4 >= 1 - r^2 with
// r = dt / dt_crit = omega_max dt / 2, the energy is bounded for all time:
//   (1 - r^2) (K + W) <= Q <= K + W,  so  K + W <= Q0 / (1 - r^2).
// The energy error is O((omega dt)^2) and does not drift; above r = 1 the top mode grows
// like |lambda|^n with lambda + 1/lambda = 2 - 4 r^2.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "engine/dynamics/simulation.hpp"
#include "../support.hpp"

using namespace lpm;
using lpm::test::block_body;

namespace {

SimulationOptions frozen(double dt) {
  SimulationOptions o;
  o.damage = false;
  o.dt = dt;
  o.allow_unstable_dt = true;  // these tests run at and above the limit on purpose
  return o;
}

// The exact spectral limit 2 / omega_max from a dense eigensolver: K's columns are -F(e_j).
double exact_limit(Simulation& sim) {
  const Eigen::MatrixXd K = lpm::test::dense_stiffness(sim);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (K + K.transpose()), Eigen::EigenvaluesOnly);
  return 2.0 / std::sqrt(eig.eigenvalues().maxCoeff() / sim.operators().mass);
}

// Q = W + K - dt^2/8 v^T K v, the quadratic invariant of the scheme (see the file comment).
double invariant(Simulation& sim) {
  const Energies e = sim.energy();
  Vec Kv;
  sim.internal_force(sim.velocity(), Kv);  // = -K v
  const double vKv = -sim.velocity().dot(Kv);
  return e.strain + e.kinetic - sim.dt() * sim.dt() / 8.0 * vKv;
}

bool all_finite(const Simulation& sim) {
  return sim.displacement().allFinite() && sim.velocity().allFinite() && sim.damage().allFinite();
}

// Components of the total momentum of a subset of particles.
std::array<double, 3> momentum_of(const Simulation& sim, const std::vector<Index>& particles) {
  std::array<double, 3> p{0, 0, 0};
  const int d = sim.dim();
  for (Index i : particles)
    for (int a = 0; a < d; ++a) p[a] += sim.operators().mass * sim.velocity()[i * d + a];
  return p;
}

struct LongRun {
  double r;             // dt / dt_crit
  double worst_invariant;
  double max_energy_ratio;  // max (K + W) / Q0
  double bound;             // 1 / (1 - r^2)
  double final_energy_ratio;
};

// n steps at dt = r * exact limit from a random state (all modes excited), sampling every
// `every` steps; frozen damage field D (empty: undamaged).
LongRun long_run(Body body, double r, Index steps, Index every, std::uint64_t seed, const Arr& D = Arr()) {
  auto rng = lpm::test::seeded_rng(seed);
  Simulation probe(Body(body), frozen(1.0));
  if (D.size()) probe.set_damage(D);
  const double limit = exact_limit(probe);
  Simulation sim(std::move(body), frozen(r * limit));
  if (D.size()) sim.set_damage(D);
  sim.set_velocity(lpm::test::random_vec(sim.operators().dofs, rng, -1.0, 1.0));
  sim.set_displacement(lpm::test::random_vec(sim.operators().dofs, rng, -1e-7, 1e-7));
  const double Q0 = invariant(sim);
  LongRun out{r, 0.0, 0.0, 1.0 / (1.0 - r * r), 0.0};
  for (Index s = 0; s < steps; s += every) {
    sim.step(every);
    const Energies e = sim.energy();
    out.max_energy_ratio = std::max(out.max_energy_ratio, (e.kinetic + e.strain) / Q0);
    if ((s / every) % 100 == 0) out.worst_invariant = std::max(out.worst_invariant, std::abs(invariant(sim) - Q0) / Q0);
  }
  out.worst_invariant = std::max(out.worst_invariant, std::abs(invariant(sim) - Q0) / Q0);
  const Energies e = sim.energy();
  out.final_energy_ratio = (e.kinetic + e.strain) / Q0;
  MESSAGE("r = " << r << ", " << steps << " steps: max |dQ|/Q0 = " << out.worst_invariant
                 << ", max (K+W)/Q0 = " << out.max_energy_ratio << " (bound " << out.bound << ")");
  return out;
}

void check_long_run(const LongRun& run, Index steps) {
  // Round-off on Q: ~1e-16 relative per operation, a few hundred operations per dof and step,
  // accumulating at worst linearly: 1e-13 per step x steps (1e-8 at 1e5 steps).
  CHECK(run.worst_invariant < 1e-13 * static_cast<double>(steps));
  // The bound K + W <= Q0 / (1 - r^2) holds exactly; round-off as above.
  CHECK(run.max_energy_ratio <= run.bound * (1 + 1e-13 * static_cast<double>(steps)));
  CHECK(run.final_energy_ratio <= run.bound * (1 + 1e-13 * static_cast<double>(steps)));
}

struct Blowup {
  std::string message;
  Index steps = 0;
  double limit = 0, dt = 0;
};

Blowup run_above(Body body, double r, std::uint64_t seed, bool damage) {
  auto rng = lpm::test::seeded_rng(seed);
  Simulation probe(Body(body), frozen(1.0));
  Blowup b;
  b.limit = exact_limit(probe);
  SimulationOptions o;
  o.damage = damage;
  o.dt = r * b.limit;
  o.allow_unstable_dt = true;
  Simulation sim(std::move(body), o);
  sim.set_velocity(lpm::test::random_vec(sim.operators().dofs, rng, -1.0, 1.0));
  b.dt = sim.dt();
  try {
    sim.step(20000);
  } catch (const lpm::Error& e) {
    b.message = e.what();
  }
  b.steps = sim.step_count();
  MESSAGE("r = " << r << ": after " << b.steps << " steps: " << b.message);
  return b;
}

// Number after `key` in `text`, NaN when absent.
double number_after(const std::string& text, const std::string& key) {
  const auto pos = text.find(key);
  if (pos == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + pos + key.size(), nullptr);
}

// Kalthoff-Winkler geometry (docs/benchmarks.md §1) scaled by `scale`
// (1 = the 100 x 200 mm plate), two RB notches 50 long at y = 75 and 125, impact on the left
// edge between them: a ramp to v0 in 1 us (Eq. 19). The paper's v0 is 16.5 m/s.
struct Impact {
  std::unique_ptr<Simulation> sim;
  SetId impact;
};
Impact kalthoff_winkler(double Dp, double v0, double scale = 1.0) {
  const double W = 0.1 * scale, H = 0.2 * scale;
  Lattice lattice(2, Dp, {0, 0, W, H});
  lattice.cut_bonds({0.0 - Dp, 0.075 * scale}, {0.05 * scale, 0.075 * scale});
  lattice.cut_bonds({0.0 - Dp, 0.125 * scale}, {0.05 * scale, 0.125 * scale});
  const SetId impact = lattice.add_set(
      [&](const double* x) { return x[0] < Dp && x[1] > 0.075 * scale && x[1] < 0.125 * scale; });
  Body body(std::move(lattice), lpm::test::steel(true), Model::PlaneStress, 9e-3);
  body.velocity_bc(impact, 0, ramp(v0, 1e-6));
  auto sim = std::make_unique<Simulation>(std::move(body));
  return {std::move(sim), impact};
}

struct ImpactResult {
  bool finite = true, monotone = true, threw = false;
  double max_speed = 0, max_damage = 0, broken = 0;
  std::string error;
};

ImpactResult run_impact(Simulation& sim, double t_end, int samples) {
  ImpactResult r;
  Arr D_prev = sim.damage();
  try {
    for (int k = 1; k <= samples; ++k) {
      sim.run_until(t_end * k / samples);
      r.finite = r.finite && all_finite(sim);
      r.monotone = r.monotone && (sim.damage() >= D_prev).all();
      D_prev = sim.damage();
      r.max_speed = std::max(r.max_speed, sim.velocity().lpNorm<Eigen::Infinity>());
    }
  } catch (const lpm::Error& e) {
    r.threw = true;
    r.error = e.what();
  }
  r.max_damage = sim.damage().maxCoeff();
  r.broken = static_cast<double>((sim.damage() >= 0.95).count());
  MESSAGE("t = " << sim.time() << " s, " << sim.step_count() << " steps: max |v| = " << r.max_speed
                 << " m/s, fully damaged particles " << r.broken << (r.threw ? ", error: " + r.error : ""));
  return r;
}

}  // namespace

TEST_SUITE("stress") {

TEST_CASE("1e5 steps at dt = 0.5 to 0.99 of the spectral limit: Q conserved, K + W bounded") {
  // 20 x 20 plane-stress steel (nu = 0.3, T != 0); the limit from a dense eigensolver.
  const Index steps = 100000;
  for (double r : {0.5, 0.8, 0.9, 0.99}) {
    CAPTURE(r);
    const LongRun run = long_run(block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 20, 20), r, steps, 10, 4242);
    check_long_run(run, steps);
  }
}

TEST_CASE("1e5 steps at 0.99 of the limit with a frozen random damage field, 2D and 3D") {
  // K(D) is symmetric, and positive semidefinite in every case tried (docs/theory.md §3), so
  // the same invariant and bound hold; the limit is that of the damaged stiffness.
  const Index steps = 100000;
  auto rng = lpm::test::seeded_rng(2718);
  {
    Body body = block_body(Model::PlaneStrain, lpm::test::concrete(), 1e-3, 20, 20);
    const Arr D = lpm::test::random_arr(body.lattice().count(), rng, 0.0, 1.0);
    check_long_run(long_run(std::move(body), 0.99, steps, 10, 2719, D), steps);
  }
  {
    Body body = block_body(Model::ThreeD, lpm::test::steel(), 1e-3, 6, 6, 6);
    const Arr D = lpm::test::random_arr(body.lattice().count(), rng, 0.0, 0.9);
    check_long_run(long_run(std::move(body), 0.99, steps, 10, 2720, D), steps);
  }
}

TEST_CASE("dt 1.01 to 1.05 x the limit: stopped with an lpm::Error naming step, time, dt and limit") {
  for (bool damage : {false, true}) {
    for (double r : {1.01, 1.02, 1.05}) {
      CAPTURE(r);
      CAPTURE(damage);
      Body body = block_body(Model::PlaneStress, lpm::test::steel(damage), 1e-3, 20, 20);
      const Blowup b = run_above(std::move(body), r, 99 + static_cast<int>(100 * r), damage);
      REQUIRE_FALSE(b.message.empty());
      // Growth |lambda|^n with lambda + 1/lambda = 2 - 4 r^2: |lambda| = 1.33 at r = 1.01, so
      // even a 1e-10 share of the 1 m/s start in the top mode passes c_l (5109 m/s) within
      // ~100 steps; detection is at most stability_check_every = 10 steps later.
      CHECK(b.steps < 500);
      CHECK(b.message.find("step " + std::to_string(b.steps + 1)) != std::string::npos);
      CHECK(b.message.find("t = ") != std::string::npos);
      CHECK(number_after(b.message, "dt = ") == doctest::Approx(b.dt).epsilon(1e-5));  // printed to 6 digits
      const double reported = number_after(b.message, "stable limit 2/omega_max = ");
      if (!damage) {
        // The message's limit is the Lanczos estimate (80 iterations): within 1e-4 of the
        // dense value on 800 dofs (engine test "stable_dt is 2 / omega_max" finds ~1e-6).
        CHECK(reported == doctest::Approx(b.limit).epsilon(1e-4));
        CHECK(number_after(b.message, "dt/limit = ") == doctest::Approx(r).epsilon(1e-4));
      } else {
        // With damage on, the growing mode breaks bonds before the check trips, and the message
        // gives the limit of that damaged state: damage only lowers the stiffness, so it is at
        // least the undamaged limit (and dt/limit may then read < 1; see docs/stability.md).
        CHECK(reported >= b.limit * (1 - 1e-4));
        // ... so the message also gives the undamaged limit, where dt/limit reads r again.
        const std::string::size_type at = b.message.find("undamaged ");
        REQUIRE(at != std::string::npos);
        const std::string rest = b.message.substr(at);
        CHECK(number_after(rest, "undamaged ") == doctest::Approx(b.limit).epsilon(1e-4));
        CHECK(number_after(rest, "dt/limit = ") == doctest::Approx(r).epsilon(1e-4));
      }
    }
  }
}

TEST_CASE("a fully damaged region: no NaN, the region carries no force, momentum conserved") {
  // A disc of D = 1 in a plate with damage on, random velocities of 5 m/s (stresses of
  // ~rho c v = 0.2 GPa, and the field evolves damage near the disc), no boundary conditions.
  // Momentum: each step adds dt sum F, zero up to round-off ~eps N max|F| dt; relative to the
  // momentum scale m sum |v| that is < 1e-12 over 2000 steps.
  auto rng = lpm::test::seeded_rng(5150);
  for (Model model : {Model::PlaneStress, Model::ThreeD}) {
    CAPTURE(to_string(model));
    const double a = 1e-3;
    Body body = model == Model::ThreeD ? block_body(model, lpm::test::steel(true), a, 12, 12, 12)
                                       : block_body(model, lpm::test::steel(true), a, 40, 40);
    const int d = body.dim();
    Simulation sim(std::move(body));
    REQUIRE(sim.damage_enabled());
    const Vec& X = sim.body().lattice().reference_position();
    const double centre = (model == Model::ThreeD ? 6 : 20) * a, radius = (model == Model::ThreeD ? 3 : 8) * a;
    Arr D = Arr::Zero(sim.particles());
    std::vector<Index> inside;
    for (Index p = 0; p < sim.particles(); ++p) {
      double r2 = 0;
      for (int k = 0; k < d; ++k) r2 += std::pow(X[p * d + k] - centre, 2);
      if (r2 < radius * radius) {
        D[p] = 1.0;
        inside.push_back(p);
      }
    }
    sim.set_damage(D);
    const Vec v = lpm::test::random_vec(sim.operators().dofs, rng, -5.0, 5.0);
    sim.set_velocity(v);
    const auto P0 = sim.momentum();
    const double scale = sim.operators().mass * v.cwiseAbs().sum();
    CHECK_NOTHROW(sim.step(2000));
    CHECK(all_finite(sim));
    CHECK((sim.damage() >= 0.0).all());
    CHECK((sim.damage() <= 1.0).all());
    for (Index p : inside) CHECK(sim.damage()[p] == 1.0);  // history keeps D = 1
    const auto P = sim.momentum();
    for (int k = 0; k < d; ++k) CHECK(std::abs(P[k] - P0[k]) <= 1e-12 * scale);
    // Inside the disc, away from its rim, every bond is fully damaged: no force at all.
    const Vec& F = sim.internal_force();
    double interior_force = 0;
    for (Index p : inside) {
      double r2 = 0;
      for (int k = 0; k < d; ++k) r2 += std::pow(X[p * d + k] - centre, 2);
      if (std::sqrt(r2) < radius - 2 * a)
        for (int k = 0; k < d; ++k) interior_force = std::max(interior_force, std::abs(F[p * d + k]));
    }
    CHECK(interior_force == 0.0);
  }
}

TEST_CASE("a body torn into four pieces: each piece keeps its own momentum") {
  // Two adjacent layers of D = 1 along x and along y cut a 40 x 40 plate into four pieces: a
  // bond between the layers has D_b = 1, and no bond (reach sqrt(2) a) spans both layers, so
  // the pieces (each with the damaged layer on its side) exchange no force. Each piece gets
  // an outward velocity of 20 m/s plus seeded noise; damage evolves inside the pieces.
  // Tolerance as for the damaged region: round-off relative to m sum |v|.
  const double a = 1e-3;
  const int n = 40, cut = 20;  // layers at cells cut - 1 and cut
  Body body = block_body(Model::PlaneStress, lpm::test::steel(true), a, n, n);
  const Lattice lattice = body.lattice();
  Simulation sim(std::move(body));
  auto rng = lpm::test::seeded_rng(8080);
  Arr D = Arr::Zero(sim.particles());
  std::array<std::vector<Index>, 4> pieces;
  Vec v = lpm::test::random_vec(sim.operators().dofs, rng, -1.0, 1.0);
  for (Index p = 0; p < sim.particles(); ++p) {
    const int i = lpm::test::cell_of(lattice, p, 0), j = lpm::test::cell_of(lattice, p, 1);
    if (i == cut - 1 || i == cut || j == cut - 1 || j == cut) D[p] = 1.0;
    const int right = i >= cut, top = j >= cut;
    pieces[right + 2 * top].push_back(p);
    v[2 * p] += right ? 20.0 : -20.0;
    v[2 * p + 1] += top ? 20.0 : -20.0;
  }
  sim.set_damage(D);
  sim.set_velocity(v);
  const double scale = sim.operators().mass * v.cwiseAbs().sum();
  std::array<std::array<double, 3>, 4> P0;
  for (int k = 0; k < 4; ++k) P0[k] = momentum_of(sim, pieces[k]);
  CHECK_NOTHROW(sim.step(1000));
  CHECK(all_finite(sim));
  for (int k = 0; k < 4; ++k) {
    CAPTURE(k);
    const auto P = momentum_of(sim, pieces[k]);
    for (int c = 0; c < 2; ++c) CHECK(std::abs(P[c] - P0[k][c]) <= 1e-12 * scale);
  }
  // They really moved apart: the pieces' centres separated by 20 m/s x t each way.
  const double t = sim.time();
  double gap = 0;
  for (Index p : pieces[3]) gap += sim.displacement()[2 * p];
  for (Index p : pieces[0]) gap -= sim.displacement()[2 * p];
  gap /= static_cast<double>(pieces[0].size());
  CHECK(gap == doctest::Approx(40.0 * t).epsilon(0.05));  // noise and elastic motion: < 5%
}

TEST_CASE("isolated particles (every bond fully damaged) move at constant velocity, exactly") {
  // D = 1 on a 3 x 3 block: its centre particle has only bonds with D_b = 1 and a zero
  // non-local weight (1 - D), so its force is exactly 0 and its velocity must not change by a
  // single bit, while the rest of the plate vibrates and damages around it.
  const double a = 1e-3;
  Body body = block_body(Model::PlaneStress, lpm::test::steel(true), a, 30, 30);
  const Lattice lattice = body.lattice();
  Simulation sim(std::move(body));
  auto rng = lpm::test::seeded_rng(6060);
  Arr D = Arr::Zero(sim.particles());
  std::vector<Index> centres;
  for (Index p = 0; p < sim.particles(); ++p) {
    const int i = lpm::test::cell_of(lattice, p, 0), j = lpm::test::cell_of(lattice, p, 1);
    for (int c : {7, 21})
      if (std::abs(i - c) <= 1 && std::abs(j - c) <= 1) {
        D[p] = 1.0;
        if (i == c && j == c) centres.push_back(p);
      }
  }
  REQUIRE(centres.size() == 2);
  sim.set_damage(D);
  sim.set_velocity(lpm::test::random_vec(sim.operators().dofs, rng, -10.0, 10.0));
  const Vec v0 = sim.velocity(), u0 = sim.displacement();
  CHECK_NOTHROW(sim.step(3000));
  CHECK(all_finite(sim));
  for (Index p : centres) {
    for (int c = 0; c < 2; ++c) {
      CHECK(sim.velocity()[2 * p + c] == v0[2 * p + c]);
      // u = u0 + n dt v summed step by step: round-off ~ n eps |v dt| (n = 3000 -> ~1e-12 rel)
      const double expected = u0[2 * p + c] + sim.time() * v0[2 * p + c];
      CHECK(sim.displacement()[2 * p + c] == doctest::Approx(expected).epsilon(1e-11));
    }
  }
}

TEST_CASE("ten times the paper's loading: a Kalthoff-Winkler impact at 165 m/s on a small plate") {
  // Dp = 2 mm (the damage law allows Dp < 2.33 mm for this steel), the full 100 x 200 mm
  // geometry (5000 particles) for the paper's 90 us. The run must stay finite, keep damage in
  // [0, 1] and non-decreasing, and break the plate (fully damaged particles appear); the
  // stability check must not trip (max |v| stays below c_l, far below it in fact).
  Impact kw = kalthoff_winkler(2e-3, 165.0);
  const ImpactResult r = run_impact(*kw.sim, 90e-6, 30);
  CHECK_FALSE(r.threw);
  CHECK(r.finite);
  CHECK(r.monotone);
  CHECK((kw.sim->damage() >= 0.0).all());
  CHECK((kw.sim->damage() <= 1.0).all());
  CHECK(r.broken > 0);
  CHECK(r.max_speed < wave_speeds(kw.sim->body().material(), Model::PlaneStress).longitudinal);
}

TEST_CASE("an unstable fracture run reports the step, dt and limit too") {
  // The same impact with dt 1.05 x the (undamaged) limit: damage only lowers the stiffness, so
  // the top mode still grows (|lambda| = 1.9 at r = 1.05) and the run stops with an lpm::Error.
  Impact probe = kalthoff_winkler(2e-3, 165.0);
  const double limit = probe.sim->stable_dt();
  Lattice lattice = probe.sim->body().lattice();
  Body body(std::move(lattice), lpm::test::steel(true), Model::PlaneStress, 9e-3);
  body.velocity_bc(probe.impact, 0, ramp(165.0, 1e-6));
  SimulationOptions o;
  o.dt = 1.05 * limit;
  o.allow_unstable_dt = true;
  Simulation sim(std::move(body), o);
  std::string message;
  try {
    sim.run_until(90e-6);
  } catch (const lpm::Error& e) {
    message = e.what();
  }
  MESSAGE(message);
  REQUIRE_FALSE(message.empty());
  CHECK(message.find("numerical instability") != std::string::npos);
  CHECK(message.find("step " + std::to_string(sim.step_count() + 1)) != std::string::npos);
  CHECK(number_after(message, "dt/limit = ") > 1.0);
}

}  // TEST_SUITE("stress")

TEST_SUITE("stress_long" * doctest::skip()) {

TEST_CASE("1e6 steps at 0.99 of the limit, 2D and 3D") {
  const Index steps = 1000000;
  check_long_run(long_run(block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 20, 20), 0.99, steps, 10, 4343),
                 steps);
  check_long_run(long_run(block_body(Model::ThreeD, lpm::test::steel(), 1e-3, 8, 8, 8), 0.99, steps, 10, 4344), steps);
}

TEST_CASE("Kalthoff-Winkler at 165 m/s with the paper's Dp = 0.5 mm and 1 mm") {
  for (double Dp : {1e-3, 0.5e-3}) {
    CAPTURE(Dp);
    Impact kw = kalthoff_winkler(Dp, 165.0);
    const ImpactResult r = run_impact(*kw.sim, 90e-6, 30);
    CHECK_FALSE(r.threw);
    CHECK(r.finite);
    CHECK(r.monotone);
    CHECK(r.broken > 0);
  }
}

}  // TEST_SUITE("stress_long")
