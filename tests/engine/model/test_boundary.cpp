// Boundary conditions: Eq. 19's ramp, prescribed velocities integrated by Eq. 17, fixed
// components, tractions (force = traction x Dp t per particle), sampling once per step, and
// the refusal of bad arguments.
#include <doctest/doctest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "engine/model/boundary.hpp"
#include "engine/dynamics/simulation.hpp"
#include "../support.hpp"

using namespace lpm;
using lpm::test::block_body;
using lpm::test::elastic_options;

namespace {

SetId left_column(Lattice& l) {
  const double a = l.spacing(), x0 = l.box()[0];
  return l.add_set([=](const double* x) { return x[0] < x0 + a; });
}
SetId right_column(Lattice& l) {
  const double a = l.spacing(), x1 = l.box()[l.dim()];
  return l.add_set([=](const double* x) { return x[0] > x1 - a; });
}

}  // namespace

TEST_SUITE("boundary") {

TEST_CASE("ramp is Eq. 19 and TimeFunction reports constants") {
  const TimeFunction r = ramp(16.5, 1e-6);
  CHECK(r(0.0) == 0.0);
  CHECK(r(0.25e-6) == doctest::Approx(16.5 * 0.25).epsilon(1e-15));
  CHECK(r(1e-6) == 16.5);
  CHECK(r(5e-6) == 16.5);
  CHECK_FALSE(r.is_constant());
  CHECK_FALSE(r.is_zero());
  const TimeFunction c(2.5), z;
  CHECK(c.is_constant());
  CHECK(c(123.0) == 2.5);
  CHECK_FALSE(c.is_zero());
  CHECK(z.is_zero());
  CHECK(TimeFunction([](double t) { return 3 * t; })(2.0) == 6.0);
  CHECK_THROWS_WITH_AS(ramp(1.0, -0.5), doctest::Contains("-0.5"), lpm::Error);
}

TEST_CASE("axis names, and axes that do not exist in the body") {
  CHECK(axis_from_string("x", 2) == 0);
  CHECK(axis_from_string("y", 2) == 1);
  CHECK(axis_from_string("z", 3) == 2);
  // One message for every binding that reads an axis (velocity_bc, reaction, solve_static...).
  CHECK_THROWS_WITH_AS(axis_from_string("z", 2), "axis 'z' does not exist in a 2D body (x or y)",
                       lpm::Error);
  CHECK_THROWS_WITH_AS(axis_from_string("w", 3), "axis 'w' is not an axis in a 3D body (x, y or z)",
                       lpm::Error);
}

TEST_CASE("bad boundary arguments are refused with a message naming the value") {
  Body body = block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 4, 4);
  const SetId s = left_column(body.lattice());
  CHECK_THROWS_WITH_AS(body.velocity_bc(s + 41, 0, 1.0), doctest::Contains(std::to_string(s + 41).c_str()), lpm::Error);
  CHECK_THROWS_WITH_AS(body.traction_bc(-3, 0, 1.0), doctest::Contains("-3"), lpm::Error);
  CHECK_THROWS_WITH_AS(body.velocity_bc(s, 2, 1.0), doctest::Contains("2"), lpm::Error);  // z in 2D
  CHECK_THROWS_WITH_AS(body.fix(s, -1), doctest::Contains("-1"), lpm::Error);
  CHECK_THROWS_WITH_AS(body.traction_bc(s, 5, 1.0), doctest::Contains("5"), lpm::Error);
  CHECK_NOTHROW(body.velocity_bc(s, 1, 1.0));
  // Thickness of a 2D body.
  CHECK_THROWS_WITH_AS(Body(lpm::test::block_lattice(2, 1e-3, 3, 3), lpm::test::steel(), Model::PlaneStress, -2.5),
                       doctest::Contains("-2.5"), lpm::Error);
  CHECK_THROWS_AS(Body(lpm::test::block_lattice(2, 1e-3, 3, 3), lpm::test::steel(), Model::PlaneStrain, 0.0),
                  lpm::Error);
  // A lattice of the wrong dimension for the model.
  CHECK_THROWS_AS(Body(lpm::test::block_lattice(3, 1e-3, 3, 3, 3), lpm::test::steel(), Model::PlaneStress),
                  lpm::Error);
}

TEST_CASE("a prescribed ramp velocity is integrated exactly by Eq. 17; fixed dofs stay put") {
  // The velocity is v(t_{m+1}) after each step and Eq. 17 is the trapezoidal rule, exact for
  // a piecewise-linear v whose kink falls on a step: u = v0 t^2 / (2 t0) for t <= t0,
  // v0 (t - t0/2) after. Tolerance: round-off of ~100 additions.
  const double a = 1e-3, v0 = 2.0;
  Body body = block_body(Model::PlaneStress, lpm::test::steel(), a, 10, 6);
  const SetId left = left_column(body.lattice()), right = right_column(body.lattice());
  const std::vector<Index> left_members = body.lattice().set(left), right_members = body.lattice().set(right);
  Simulation probe(Body(body), elastic_options());
  const double dt = probe.dt(), t0 = 20 * dt;
  body.velocity_bc(left, 0, ramp(v0, t0));
  body.fix(right, 0);
  body.fix(right, 1);
  Simulation sim(std::move(body), elastic_options());
  const int d = 2;
  for (int n : {5, 15, 20, 30, 60}) {
    sim.step(n - sim.step_count());
    const double t = n * dt;
    const double expected = t <= t0 ? v0 * t * t / (2 * t0) : v0 * (t - t0 / 2);
    const double v_expected = std::min(t / t0, 1.0) * v0;
    for (Index p : left_members) {
      CHECK(sim.displacement()[d * p] == doctest::Approx(expected).epsilon(1e-12));
      CHECK(sim.velocity()[d * p] == doctest::Approx(v_expected).epsilon(1e-12));
    }
    // Fixed: v = 0 exactly. u is advanced as u + dt v + dt^2/(2m) F, then corrected by
    // -dt/2 (v_free - 0): the two dt^2 F / 2m terms cancel to round-off only, leaving
    // ~eps_mach of a step's free displacement per step.
    const double u_scale = lpm::test::max_abs(sim.displacement());
    for (Index p : right_members) {
      CHECK(std::abs(sim.displacement()[d * p]) <= 1e-13 * u_scale);
      CHECK(std::abs(sim.displacement()[d * p + 1]) <= 1e-13 * u_scale);
      CHECK(sim.velocity()[d * p] == 0.0);
      CHECK(sim.velocity()[d * p + 1] == 0.0);
    }
  }
  // The transverse component of the driven set is free: the Poisson effect moves it.
  double transverse = 0.0;
  for (Index p : left_members) transverse = std::max(transverse, std::abs(sim.displacement()[d * p + 1]));
  CHECK(transverse > 0.0);
}

TEST_CASE("a later velocity condition on the same dofs overrides the earlier one") {
  const double a = 1e-3;
  Body body = block_body(Model::PlaneStrain, lpm::test::steel(), a, 6, 4);
  const SetId left = left_column(body.lattice());
  body.velocity_bc(left, 0, 1.0);
  body.velocity_bc(left, 0, 3.0);
  Simulation sim(std::move(body), elastic_options());
  sim.step(7);
  for (Index p : sim.body().lattice().set(left))
    CHECK(sim.displacement()[2 * p] == doctest::Approx(3.0 * 7 * sim.dt()).epsilon(1e-12));
}

TEST_CASE("a constant traction adds momentum at the rate traction x Dp t x particles") {
  // Internal forces cancel (Eq. 3 antisymmetry), so dP/dt is the external force exactly;
  // the integrator adds dt F per step. Tolerance: round-off against |P|.
  const double a = 1e-3, t_h = 0.02, traction = 1e6;
  for (Model model : {Model::PlaneStress, Model::ThreeD}) {
    CAPTURE(to_string(model));
    Body body = model == Model::ThreeD ? block_body(model, lpm::test::concrete(), a, 6, 4, 3)
                                       : block_body(model, lpm::test::concrete(), a, 8, 5, 1, {0, 0, 0}, t_h);
    const SetId right = right_column(body.lattice());
    const auto n = static_cast<double>(body.lattice().set(right).size());
    const double area = model == Model::ThreeD ? a * a : a * t_h;
    CHECK(body.particle_area() == doctest::Approx(area).epsilon(1e-15));
    body.traction_bc(right, 0, traction);
    Simulation sim(std::move(body), elastic_options());
    sim.step(40);
    const auto P = sim.momentum();
    const double expected = traction * area * n * sim.time();
    CHECK(P[0] == doctest::Approx(expected).epsilon(1e-11));
    CHECK(std::abs(P[1]) <= 1e-11 * expected);
  }
}

TEST_CASE("a ramped traction is sampled at mid-step: momentum is its exact integral") {
  // Forces are evaluated at t_{m+1/2}, so the traction is too; the midpoint rule is exact
  // for a linear ramp: P = A n sigma0 t^2 / (2 t0) while t <= t0.
  const double a = 1e-3, sigma0 = 2e6;
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), a, 8, 5);
  const SetId top = body.lattice().add_set([&](const double* x) { return x[1] > 4 * a; });
  const auto n = static_cast<double>(body.lattice().set(top).size());
  Simulation probe(Body(body), elastic_options());
  const double t0 = 50 * probe.dt();
  body.traction_bc(top, 1, ramp(sigma0, t0));
  Simulation sim(std::move(body), elastic_options());
  sim.step(30);
  const double t = sim.time();
  CHECK(sim.momentum()[1] == doctest::Approx(a * 1.0 * n * sigma0 * t * t / (2 * t0)).epsilon(1e-11));
}

TEST_CASE("boundary functions are sampled once per step, not per particle") {
  const double a = 1e-3;
  Body body = block_body(Model::PlaneStress, lpm::test::steel(), a, 8, 8);
  const SetId left = left_column(body.lattice()), right = right_column(body.lattice());
  int velocity_calls = 0, traction_calls = 0;
  body.velocity_bc(left, 0, TimeFunction([&](double t) { ++velocity_calls; return 1e3 * t; }));
  body.traction_bc(right, 0, TimeFunction([&](double t) { ++traction_calls; return 1e9 * t; }));
  Simulation sim(std::move(body), elastic_options());
  const int before_v = velocity_calls, before_t = traction_calls;
  CHECK(before_v <= 1);  // at most the initial value at t = 0
  sim.step(25);
  CHECK(velocity_calls - before_v == 25);
  CHECK(traction_calls - before_t == 25);
}

TEST_CASE("a throwing boundary function stops the run at the last completed step") {
  // simulation.hpp: the exception propagates and the state is that of the last completed
  // step; compared with an identical run stopped there.
  const double a = 1e-3;
  auto make = [&](double t_fail) {
    Body body = block_body(Model::PlaneStress, lpm::test::steel(), a, 10, 6);
    const SetId left = left_column(body.lattice());
    body.velocity_bc(left, 0, TimeFunction([t_fail](double t) {
      if (t > t_fail) throw std::runtime_error("boundary callback failed");
      return 1.0;
    }));
    return body;
  };
  Simulation reference(make(1.0), elastic_options());
  const double dt = reference.dt();
  Simulation sim(make(12.5 * dt), elastic_options());
  CHECK_THROWS_WITH_AS(sim.step(100), "boundary callback failed", std::runtime_error);
  // The step that would end at 13 dt sampled v(13 dt) and threw: 12 steps are complete.
  CHECK(sim.step_count() == 12);
  CHECK(sim.time() == doctest::Approx(12 * dt).epsilon(1e-14));
  reference.step(12);
  CHECK(lpm::test::max_abs(sim.displacement() - reference.displacement()) == 0.0);
  CHECK(lpm::test::max_abs(sim.velocity() - reference.velocity()) == 0.0);
  CHECK(sim.energy().external_work == reference.energy().external_work);
  // Stepping again re-raises (the function still throws) and does not advance.
  CHECK_THROWS_AS(sim.step(1), std::runtime_error);
  CHECK(sim.step_count() == 12);
}

}  // TEST_SUITE
