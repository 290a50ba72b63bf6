// Contact within a body (engine/dynamics/contact.hpp): two halves of a plate cut apart by a
// remove-bond notch along their whole width are thrown at each other. Without contact they
// pass through each other; with it they bounce, no particle crosses the cut, and the energy
// the step conserves includes the contact energy. Where bonds join every close pair (an
// intact plate), contact changes nothing, bit for bit; a restart is bit for bit.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>

#include "../support.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/io/checkpoint.hpp"

using namespace lpm;

namespace {
constexpr double a = 1e-3;
constexpr int nx = 12, ny = 10;  // the cut at y = 5 a, between rows 4 and 5

Body cut_plate() {
  Body body = test::block_body(Model::PlaneStress, test::steel(), a, nx, ny);
  body.lattice().cut_bonds({-a, 5 * a}, {(nx + 1) * a, 5 * a});
  return body;
}

SimulationOptions options(bool contact) {
  SimulationOptions o = test::elastic_options();
  if (contact) o.contact = ContactOptions{};
  return o;
}

// The halves approach at v0 each: the top one down, the bottom one up.
void throw_halves(Simulation& sim, double v0) {
  const Vec& X = sim.body().lattice().reference_position();
  Vec v = Vec::Zero(X.size());
  for (Index p = 0; p < sim.particles(); ++p) v[2 * p + 1] = X[2 * p + 1] > 5 * a ? -v0 : v0;
  sim.set_velocity(v);
}

// The smallest y gap between a top-half and a bottom-half particle of the same column: below
// zero, the halves have passed through each other.
double smallest_gap(const Simulation& sim) {
  const Vec x = sim.position();
  const Vec& X = sim.body().lattice().reference_position();
  double gap = 1e9;
  for (Index p = 0; p < sim.particles(); ++p) {
    if (std::abs(X[2 * p + 1] - 5.5 * a) > 0.1 * a) continue;  // row 5, the top face
    for (Index q = 0; q < sim.particles(); ++q)
      if (std::abs(X[2 * q + 1] - 4.5 * a) < 0.1 * a && std::abs(X[2 * q] - X[2 * p]) < 0.1 * a)
        gap = std::min(gap, x[2 * p + 1] - x[2 * q + 1]);
  }
  return gap;
}

double held(Simulation& sim) {  // kinetic + strain + contact energy
  const Energies e = sim.energy();
  return e.kinetic + e.strain + e.potential;
}

bool same(const Vec& x, const Vec& y) {
  return x.size() == y.size() && std::memcmp(x.data(), y.data(), sizeof(double) * x.size()) == 0;
}
}  // namespace

TEST_SUITE("contact") {
  TEST_CASE("contact: halves cut apart bounce instead of passing through, energy conserved") {
    // 10 m/s each way: the faces, a apart, close the gap to d_c = 0.9 a in 5 us; the contact
    // stops them and throws them back.
    const double v0 = 10.0;
    // The change of kinetic + strain + contact energy once the halves have parted (40 us),
    // and the largest during the run, at the step dt.
    struct Bounce {
      double after, largest, least_gap, vy_top;
      Index rebuilds;
    };
    const auto bounce = [&](std::optional<double> dt) {
      SimulationOptions o = options(true);
      o.dt = dt;
      Simulation sim(cut_plate(), o);
      throw_halves(sim, v0);
      const double E0 = held(sim);
      Bounce b{0, 0, 1e9, 0, 0};
      const Index steps = static_cast<Index>(std::ceil(40e-6 / sim.dt()));
      for (Index s = 0; s < steps; ++s) {
        sim.step();
        b.least_gap = std::min(b.least_gap, smallest_gap(sim));
        b.largest = std::max(b.largest, std::abs(held(sim) - E0) / E0);
      }
      b.after = std::abs(held(sim) - E0) / E0;
      CHECK(sim.contact()->pairs_in_contact() == 0);  // parted
      const Vec& X = sim.body().lattice().reference_position();
      for (Index p = 0; p < sim.particles(); ++p)
        if (X[2 * p + 1] > 5 * a) b.vy_top += sim.velocity()[2 * p + 1];
      b.rebuilds = sim.contact()->rebuilds();
      return b;
    };
    Simulation free(cut_plate(), options(false)), with(cut_plate(), options(true));
    REQUIRE(with.contact() != nullptr);
    CHECK(with.contact()->distance() == doctest::Approx(0.9 * a));
    throw_halves(free, v0);
    free.step(static_cast<Index>(std::ceil(80e-6 / free.dt())));  // 1.6 a of relative travel
    CHECK(smallest_gap(free) < 0.0);  // without contact the faces cross: the test can fail
    const Bounce b = bounce(std::nullopt), half = bounce(0.5 * with.dt());
    // With contact no face particle comes within kContactClosest d_c of the other face (add()
    // would have thrown), the list was rebuilt as the faces moved, and the bounce reversed
    // the halves: the top one moves up.
    CHECK(b.least_gap > kContactClosest * with.contact()->distance());
    CHECK(b.rebuilds >= 1);
    CHECK(b.vy_top > 0.0);
    CHECK(half.vy_top > 0.0);
    // Elastic contact stores and returns its energy: what the step loses is the scheme's
    // error, second order in dt (docs/stability.md; the contact force is continuous, zero at
    // r = d_c), so halving dt divides it by 4 or more (more here: at the default step, near
    // the stable limit, the impact's fastest waves take most of it; 3 leaves room for noise).
    MESSAGE("relative change of kinetic + strain + contact energy once parted: ", b.after,
            " at dt, ", half.after, " at dt / 2 (largest during the run ", b.largest, ", ",
            half.largest, ")");
    CHECK(b.after / half.after > 3.0);
    CHECK(half.after < 5e-3);
    // In contact too, the contact energy counted: at peak compression most of the kinetic
    // energy is the contact's and the strain's, so leaving it out would miss tens of percent.
    CHECK(half.largest < 1e-2);
  }

  TEST_CASE("contact: no force where bonds join every close pair (an intact plate), bit for bit") {
    // A plate squeezed by 5%: unbonded neighbours are 2 a apart, 1.9 a squeezed, beyond d_c.
    const auto squeezed = [](Simulation& sim) {
      const Vec& X = sim.body().lattice().reference_position();
      Vec u(X.size());
      for (Index q = 0; q < X.size(); ++q) u[q] = -0.05 * X[q];
      sim.set_displacement(u);
    };
    const auto intact = [] {
      return test::block_body(Model::PlaneStress, test::steel(), a, nx, ny);
    };
    SimulationOptions o = options(true), bare = options(false);
    o.dt = bare.dt = Simulation(intact(), o).dt();  // the same step: contact lowers the default
    Simulation with(intact(), o), without(intact(), bare);
    squeezed(with);
    squeezed(without);
    with.step(50);
    without.step(50);
    CHECK(same(with.displacement(), without.displacement()));
    CHECK(same(with.velocity(), without.velocity()));
    CHECK(with.contact()->pairs_in_contact() == 0);
  }

  TEST_CASE("contact: in the stable step's bound; bad options refused") {
    Simulation without(cut_plate(), options(false)), with(cut_plate(), options(true));
    // Weyl's inequality, as for every force term: lambda_max adds the contact's bound.
    const double bound = with.contact()->stiffness_bound();
    CHECK(bound > 0.0);
    CHECK(
        with.dt_limit() ==
        doctest::Approx(2.0 / std::sqrt(4.0 / (without.dt_limit() * without.dt_limit()) + bound)));
    CHECK(with.dt() <= with.dt_limit());
    SimulationOptions o = options(true);
    o.contact->distance = a;  // bonded first neighbours would touch
    CHECK_THROWS_WITH_AS(Simulation(cut_plate(), o), doctest::Contains("contact distance"), Error);
    o.contact->distance.reset();
    o.contact->stiffness_factor = 0.0;
    CHECK_THROWS_WITH_AS(Simulation(cut_plate(), o), doctest::Contains("stiffness_factor"), Error);
    // A far-flung particle (a blow-up's first steps) neither hangs the cell list, which
    // coarsens its cells to a few per candidate, nor overflows its counts (the sanitizer
    // build runs this too); the step may end in the stability check's error.
    Simulation far(cut_plate(), options(true));
    Vec u = Vec::Zero(far.displacement().size());
    u[0] = 1e300;
    far.set_displacement(u);
    try {
      far.step();
    } catch (const Error&) {
    }
    CHECK(far.contact()->rebuilds() == 1);
  }

  TEST_CASE("contact: a restart mid-bounce continues bit for bit") {
    Simulation sim(cut_plate(), options(true)), again(cut_plate(), options(true));
    throw_halves(sim, 10.0);
    const Index half = static_cast<Index>(std::ceil(6e-6 / sim.dt()));  // in contact by then
    sim.step(half);
    REQUIRE(sim.contact()->pairs_in_contact() > 0);
    const Checkpoint c = make_checkpoint(sim);
    restore_checkpoint(again, c, "memory");
    sim.step(200);
    again.step(200);
    CHECK(same(sim.displacement(), again.displacement()));
    CHECK(same(sim.velocity(), again.velocity()));
  }
}
