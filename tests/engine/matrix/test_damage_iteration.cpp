// The damage iteration of a quasi-static load step (engine/matrix/damage_iteration.hpp), one
// for the serial and the distributed solvers: its fixed point, Eq. 5 and irreversibility, and
// the damage it refuses.
#include <doctest/doctest.h>

#include "../support.hpp"
#include "engine/matrix/damage_iteration.hpp"
#include "engine/model/operators.hpp"

using namespace lpm;

namespace {
// A concrete plate of n x n cells and its operators, with H_S = 0.3.
struct Plate {
  Material m = test::concrete(true);
  Body body;
  Operators ops;
  DamageLaw law = DamageLaw::with_H_S(*m.strength, 0.3);
  explicit Plate(int n)
      : body(test::block_body(Model::PlaneStress, m, 1e-3, n, n)), ops(assemble_operators(body)) {}
};
}  // namespace

TEST_SUITE("damage_iteration") {
  TEST_CASE("damage iteration: Eq. 5 of the history at a given solution, kept when unloaded") {
    const Plate plate(16);
    const Material& m = plate.m;
    const Body& body = plate.body;
    const Operators& ops = plate.ops;
    const DamageLaw& law = plate.law;
    DamageIteration it(ops, law, QuasiStaticOptions{});
    // u = e0 x: sigma_xx = E e0 / (1 - nu^2) = 1.2 sigma_U in the interior (docs/theory.md §3).
    const double e0 = 1.2 * *m.strength * (1 - m.nu * m.nu) / m.E;
    const Vec& X = body.lattice().reference_position();
    Vec u = Vec::Zero(X.size());
    for (Index p = 0; p < ops.particles; ++p) u[2 * p] = e0 * X[2 * p];
    int solves = 0;
    // A "solver" whose solution does not depend on D: the second iteration changes nothing.
    const auto r = it.step([&](const Arr&) -> const Vec& {
      ++solves;
      return u;
    });
    CHECK(r.converged);
    CHECK(r.iterations == 2);
    CHECK(solves == 2);
    CHECK(r.damage_change == 0.0);
    int inner = 0;
    for (Index p = 0; p < ops.particles; ++p) {
      CHECK(it.damage()[p] == law.damage(it.history()[p]));
      if (!test::is_inner(body.lattice(), p, 4)) continue;
      ++inner;
      CHECK(it.history()[p] == doctest::Approx(1.2 * *m.strength).epsilon(1e-9));
      CHECK(it.damage()[p] > 0.0);
    }
    CHECK(inner == 64);
    CHECK(it.max_damage() == it.damage().maxCoeff());
    // Unloaded: the history and the damage stay (Eq. 5's history is a running maximum).
    const Arr before = it.damage();
    const Vec zero = Vec::Zero(u.size());
    const auto r0 = it.step([&](const Arr&) -> const Vec& { return zero; });
    CHECK(r0.converged);
    CHECK(r0.iterations == 1);
    CHECK((it.damage() == before).all());
  }

  TEST_CASE("damage iteration: damage outside [0, 1] and bad options refused") {
    const Plate plate(4);
    const Operators& ops = plate.ops;
    const DamageLaw& law = plate.law;
    DamageIteration it(ops, law, QuasiStaticOptions{});
    Arr D = Arr::Zero(ops.particles);
    D[3] = 1.5;
    CHECK_THROWS_WITH_AS(it.set_damage(D), doctest::Contains("must lie in [0, 1]"), Error);
    D[3] = -0.1;
    CHECK_THROWS_AS(it.set_damage(D), Error);
    D[3] = 0.5;
    it.set_damage(D);
    CHECK(it.damage()[3] == 0.5);
    CHECK(law.damage(it.history()[3]) == doctest::Approx(0.5).epsilon(1e-12));
    QuasiStaticOptions bad;
    bad.max_iterations = 0;
    CHECK_THROWS_AS(DamageIteration(ops, law, bad), Error);
  }

}  // TEST_SUITE
