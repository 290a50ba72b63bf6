// Force terms (engine/dynamics/force_term.hpp): a term registered through
// SimulationOptions::force_terms, test-only, is stepped as its own phase, enters the stable
// step's bound and the energy balance, without an edit of the step.
#include <doctest/doctest.h>

#include <cmath>
#include <memory>
#include <optional>

#include "../support.hpp"
#include "engine/dynamics/simulation.hpp"

using namespace lpm;

namespace {
// An elastic foundation: F = -kappa m u on every dof, energy kappa m |u|^2 / 2. Its
// stiffness is kappa M, so lambda_max(M^-1 K) rises by exactly kappa.
class Foundation final : public ForceTerm {
 public:
  Foundation(double kappa, double mass) : kappa_(kappa), mass_(mass) {}
  std::string name() const override { return "foundation"; }
  void add(const Vec& u_half, double, Vec& F) override { F.noalias() -= (kappa_ * mass_) * u_half; }
  double stiffness_bound() const override { return kappa_; }
  double energy(const Vec& u) const override { return 0.5 * kappa_ * mass_ * u.squaredNorm(); }

 private:
  double kappa_, mass_;
};

SimulationOptions with_foundation(double kappa, std::optional<double> dt = {}) {
  SimulationOptions o = test::elastic_options();
  o.dt = dt;
  o.force_terms.push_back([kappa](const Body&, const Operators& ops) {
    return std::make_unique<Foundation>(kappa, ops.mass);
  });
  return o;
}

Body plate() { return test::block_body(Model::PlaneStress, test::concrete(), 1e-3, 20, 20); }

// A smooth displacement, the lowest modes mostly: the scheme's energy error goes as
// (omega dt)^2 for the modes it excites (docs/stability.md).
Vec smooth_displacement(const Simulation& sim) {
  const Vec& X = sim.body().lattice().reference_position();
  Vec u(X.size());
  for (Index p = 0; p < sim.particles(); ++p) {
    u[2 * p] = 1e-6 * std::sin(M_PI * X[2 * p] / 0.02);
    u[2 * p + 1] = 1e-6 * std::cos(M_PI * X[2 * p + 1] / 0.02);
  }
  return u;
}
}  // namespace

TEST_SUITE("force_term") {
  TEST_CASE("force term: a phase of its own after the forces, in the stable step's bound") {
    // kappa above the bonds' lambda_max (4 / dt_limit^2 = 8.5e13 here): the default step, Eq.
    // 15's 0.8 Dp / c alone, would be unstable, and the cap below the limit takes over.
    const double kappa = 1e14;
    Simulation bare(plate(), test::elastic_options());
    Simulation with(plate(), with_foundation(kappa));
    const auto names = with.phase_names();
    const auto at = [&](const char* n) {
      return std::find(names.begin(), names.end(), n) - names.begin();
    };
    REQUIRE(at("foundation") < static_cast<long>(names.size()));
    CHECK(at("forces") + 1 == at("foundation"));
    CHECK(at("foundation") + 1 == at("correct"));
    // lambda adds (Weyl; here exactly, as the foundation's M^-1 K is kappa I).
    const double l_bare = 4 / (bare.dt_limit() * bare.dt_limit());
    const double l_with = 4 / (with.dt_limit() * with.dt_limit());
    CHECK(l_with == doctest::Approx(l_bare + kappa).epsilon(1e-12));
    CHECK(bare.dt() < kDtLimitFraction * bare.dt_limit());   // Eq. 15 without the term
    CHECK(with.dt() == kDtLimitFraction * with.dt_limit());  // the cap with it
    // A step between the two limits, stable without the term, is refused with it.
    SimulationOptions o = with_foundation(kappa, 0.5 * (bare.dt_limit() + with.dt_limit()));
    CHECK_THROWS_WITH_AS(Simulation(plate(), o), doctest::Contains("exceeds the stable limit"),
                         Error);
  }

  TEST_CASE("force term: its energy closes the balance of a free vibration") {
    // Its omega^2 about 3 times the plate's lowest elastic one (pi c / L, c = 3.6 km/s, L =
    // 20 mm); dt a quarter of the default.
    const double kappa = 1e12, dt = 5e-8;
    Simulation sim(plate(), with_foundation(kappa, dt));
    sim.set_displacement(smooth_displacement(sim));
    const Energies e0 = sim.energy();
    REQUIRE(e0.potential > 0.5 * e0.strain);  // the foundation holds a good part of it
    const double total0 = e0.kinetic + e0.strain + e0.potential;
    double worst = 0, worst_without = 0;
    for (int k = 0; k < 20; ++k) {
      sim.step(50);
      const Energies e = sim.energy();
      CHECK(e.external_work == 0.0);
      worst = std::max(worst, std::abs(e.dissipated_balance() + total0) / total0);
      worst_without = std::max(worst_without, std::abs(e.kinetic + e.strain - total0) / total0);
    }
    // No boundary, no damage: the balance W - K - U - potential stays -total0 but for the
    // scheme's bounded energy error. The predictor-corrector is Stormer-Verlet, whose energy
    // oscillates within about (omega dt)^2 / 4 of a conserved one (Hairer, Lubich & Wanner,
    // Geometric Numerical Integration, 2006, §I.1.4 and §IX): 8e-4 for omega^2 = kappa +
    // (pi c / L)^2 at dt = 5e-8 s; 2e-3 leaves room for the higher modes the field excites.
    // Left out of the balance, the foundation's share shows as a false dissipation of tens of %.
    CHECK(worst < 2e-3);
    CHECK(worst_without > 0.1);
  }

}  // TEST_SUITE
