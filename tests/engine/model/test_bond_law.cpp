// The bond-law interface (engine/model/bond_law.hpp): Eq. 3 built in, a second law
// registered here, test-only, that the force, f0 and the strain energy take through
// InternalForce's generic pass without an edit of the passes.
#include <doctest/doctest.h>

#include <memory>
#include <random>

#include "../support.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/model/bond_law.hpp"

using namespace lpm;

namespace {
// Half of Eq. 3, force and energy: halving is exact in floating point, so its force must be
// Eq. 3's times one half, bit for bit.
class Half final : public BondLaw {
 public:
  std::string name() const override { return "test_half"; }
  double force(double a, double k, double dl, double t, double si, double sj) const override {
    return 0.5 * Eq3::force(a, k, dl, t, si, sj);
  }
  double bond_energy(double k, double dl) const override { return 0.5 * Eq3::bond_energy(k, dl); }
};

SimulationOptions with_law(const std::string& law) {
  register_bond_law("test_half", [] { return std::make_shared<const Half>(); });
  SimulationOptions o;
  o.bond_law = law;
  o.H_S = 0.3;
  return o;
}

Vec random_displacement(const Simulation& sim, std::uint64_t seed) {
  auto rng = test::seeded_rng(seed);
  return test::random_vec(sim.dofs(), rng, -1e-7, 1e-7);
}
}  // namespace

TEST_SUITE("bond_law") {
  TEST_CASE("bond law registry: eq3 built in, unknown names refused with the registered ones") {
    CHECK(is_bond_law("eq3"));
    CHECK(make_bond_law("eq3")->is_eq3());
    CHECK_THROWS_WITH_AS(make_bond_law("no_such"),
                         doctest::Contains("unknown bond law 'no_such' (registered: "), Error);
    CHECK_THROWS_AS(register_bond_law("eq3", [] { return std::make_shared<const Half>(); }), Error);
    SimulationOptions o;
    o.bond_law = "no_such";
    CHECK_THROWS_AS(validate_options(o, test::concrete(true)), OptionError);
    o = with_law("test_half");
    o.tension_only_damage = true;
    CHECK_THROWS_AS(validate_options(o, test::concrete(true)), OptionError);
  }

  TEST_CASE("bond law: a registered second law drives the force, f0 and the strain energy") {
    for (double nu : {0.2, 1.0 / 3.0}) {  // T != 0 (the non-local term) and T = 0 (Table 1)
      INFO("nu = " << nu);
      const Material m = test::with_nu(test::concrete(true), nu);
      Simulation eq3(test::block_body(Model::PlaneStress, m, 1e-3, 12, 12), with_law("eq3"));
      Simulation half(test::block_body(Model::PlaneStress, m, 1e-3, 12, 12), with_law("test_half"));
      auto rng = test::seeded_rng(3);
      const Arr D = test::random_arr(eq3.particles(), rng, 0.0, 0.9);
      const Vec u = random_displacement(eq3, 5);
      for (Simulation* s : {&eq3, &half}) {
        s->set_damage(D);
        s->set_displacement(u);
      }
      // The damaged force (the step's pass) and the undamaged stress (f0, the damage phase's).
      const Vec F = eq3.internal_force(), Fh = half.internal_force();
      CHECK(test::same_bits(Vec(0.5 * F), Fh));
      const Vec s0 = eq3.undamaged_stress(), sh = half.undamaged_stress();
      CHECK(test::same_bits(Vec(0.5 * s0), sh));
      const bool local_only = eq3.operators().T == 0.0;
      CHECK(local_only == (nu > 0.3));  // Table 1's T vanishes at nu = 1/3 in plane stress
      if (local_only) {                 // the law's energy is its local part: all of it when T = 0
        CHECK(half.energy().strain == doctest::Approx(0.5 * eq3.energy().strain).epsilon(1e-12));
      }
      // And it steps: the damage phase reads the law's f0.
      eq3.step(3);
      half.step(3);
      CHECK(half.step_count() == 3);
      CHECK(!test::same_bits(eq3.displacement(), half.displacement()));
    }
  }

}  // TEST_SUITE
