// Runs an elastic plate pulled at one edge for 50 steps through the installed engine and
// checks the energy balance of the scheme (docs/theory.md §2): external work = kinetic +
// strain energy, to 1% (the bounded energy error of Eqs. 13-17 at this step is ~0.1%).
#include <cmath>
#include <cstdio>

#include "engine/dynamics/simulation.hpp"

int main() {
  lpm::Material steel;
  steel.E = 190e9;
  steel.nu = 0.3;
  steel.rho = 8000.0;
  const double a = 1e-3;
  lpm::Body body(lpm::Lattice(2, a, {0.0, 0.0, 20 * a, 10 * a}), steel, lpm::Model::PlaneStress, 0.01);
  const lpm::SetId left = body.lattice().add_set([&](const double* x) { return x[0] < a; });
  body.velocity_bc(left, 0, lpm::ramp(-1.0, 2e-6));
  lpm::Simulation sim(std::move(body));
  sim.step(50);
  const lpm::Energies e = sim.energy();
  const double error = std::abs(e.external_work - e.kinetic - e.strain) / e.external_work;
  std::printf("lpm %s downstream: %lld particles, %d steps, W = %.6g J, K + U = %.6g J, error %.2e\n",
              LPM_VERSION, static_cast<long long>(sim.particles()), static_cast<int>(sim.step_count()),
              e.external_work, e.kinetic + e.strain, error);
  return e.external_work > 0 && error < 1e-2 ? 0 : 1;
}
