// The damage-criterion interface (engine/model/criterion.hpp): the registry, Rankine's
// equivalent stress, and a second criterion registered here, test-only, that the
// stress/history pass calls without an edit of the pass (issue: rooms for what comes next).
#include <doctest/doctest.h>

#include <memory>
#include <random>

#include "../support.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/model/criterion.hpp"
#include "engine/model/stress.hpp"

using namespace lpm;

namespace {
// Twice Rankine's <sigma_1>: a material that fails at half its strength. Doubling is exact
// in floating point, so its history must be Rankine's times two, bit for bit.
class Doubled final : public DamageCriterion {
 public:
  std::string name() const override { return "test_doubled"; }
  double equivalent(const double* s, int dim) const override {
    return 2.0 * largest_principal(s, dim);
  }
};

void register_doubled() {
  register_damage_criterion("test_doubled", [] { return std::make_shared<const Doubled>(); });
}

// u = e0 x along x on a 16 x 16 plate: sigma_xx = E e0 / (1 - nu^2) in the interior
// (docs/theory.md §3), 0.6 of the strength, then one step.
std::unique_ptr<Simulation> stretched(const std::string& criterion) {
  SimulationOptions o;
  o.damage_criterion = criterion;
  o.H_S = 0.3;
  const Material m = test::concrete(true);
  Body body = test::block_body(Model::PlaneStress, m, 1e-3, 16, 16);
  auto sim = std::make_unique<Simulation>(std::move(body), o);
  const double e0 = 0.6 * *m.strength * (1 - m.nu * m.nu) / m.E;
  const Vec& X = sim->body().lattice().reference_position();
  Vec u = Vec::Zero(X.size());
  for (Index p = 0; p < sim->particles(); ++p) u[2 * p] = e0 * X[2 * p];
  sim->set_displacement(u);
  sim->step();
  return sim;
}
}  // namespace

TEST_SUITE("criterion") {
  TEST_CASE(
      "criterion registry: rankine built in, unknown names refused with the registered ones") {
    CHECK(is_damage_criterion("rankine"));
    CHECK(make_damage_criterion("rankine")->is_rankine());
    CHECK_THROWS_WITH_AS(make_damage_criterion("no_such"),
                         doctest::Contains("unknown damage criterion 'no_such' (registered: "),
                         Error);
    CHECK_THROWS_AS(
        register_damage_criterion("rankine", [] { return std::make_shared<const Doubled>(); }),
        Error);
    SimulationOptions o;
    o.damage_criterion = "no_such";
    try {
      validate_options(o, test::concrete(true));
      FAIL("an unknown criterion was accepted");
    } catch (const OptionError& e) {
      CHECK(e.option() == "damage_criterion");
      CHECK(std::string(e.detail()).find("'rankine'") != std::string::npos);
    }
  }

  TEST_CASE("criterion: Rankine's equivalent stress is max_principal's, 2D and 3D") {
    auto rng = test::seeded_rng(7);
    std::uniform_real_distribution<double> d(-1e7, 1e7);
    const RankineCriterion rankine;
    for (int dim : {2, 3}) {
      const int V = dim == 2 ? 3 : 6;
      const Index N = 50;
      Vec sigma(V * N);  // component-major, as max_principal takes it
      for (Index k = 0; k < sigma.size(); ++k) sigma[k] = d(rng);
      Arr s1(N);
      max_principal(sigma, dim, N, s1);
      for (Index I = 0; I < N; ++I) {
        double s[6];
        for (int c = 0; c < V; ++c) s[c] = sigma[c * N + I];
        CHECK(rankine.equivalent(s, dim) == s1[I]);  // the same functions: the same bits
      }
    }
  }

  TEST_CASE("criterion: a registered second criterion drives the history and the damage") {
    register_doubled();
    const auto r = stretched("rankine");
    const auto t = stretched("test_doubled");
    // The step's displacement does not depend on the criterion (its force uses the damage
    // before the step: none), so the two histories differ by the criterion alone.
    REQUIRE(test::same_bits(r->displacement(), t->displacement()));
    const Lattice& lat = r->body().lattice();
    int inner = 0;
    for (Index p = 0; p < lat.count(); ++p) {
      const double hr = r->stress_history()[p], ht = t->stress_history()[p];
      CHECK(ht == 2.0 * hr);
      if (!test::is_inner(lat, p, 4)) continue;
      ++inner;
      // Interior: Rankine reads 0.6 sigma_U (Hooke's law, to round-off), below the strength,
      // no damage; twice it is 1.2 sigma_U, above: Eq. 5's damage of that history.
      CHECK(hr == doctest::Approx(0.6 * 4.5e6).epsilon(1e-9));
      CHECK(r->damage()[p] == 0.0);
      CHECK(t->damage()[p] == r->damage_law()->damage(ht));
      CHECK(t->damage()[p] > 0.0);
    }
    CHECK(inner == 64);
    // A checkpoint of one criterion is not restored into a simulation of the other.
    const auto fr = r->fingerprint(r->time()), ft = t->fingerprint(t->time());
    bool parameters_differ = false;
    for (std::size_t k = 0; k < fr.size(); ++k)
      if (fr[k].name == "parameters") parameters_differ = fr[k].hash != ft[k].hash;
    CHECK(parameters_differ);
  }

}  // TEST_SUITE
