// A small engine demo (used until the Lua runner exists): a 2D steel strip pulled at one
// end by a velocity ramp (Eq. 19); prints the energy balance and the wave arrival.
#include <cstdio>

#include "engine/simulation.hpp"

int main() {
  using namespace lpm;
  Material steel{190e9, 0.3, 8000, 1.9e9, 22130};
  Lattice lattice(2, 1e-3, {0, 0, 0.2, 0.05});
  Body body(std::move(lattice), steel, Model::PlaneStress, 0.01);
  const SetId left = body.lattice().add_set([](const double* x) { return x[0] < 1e-3; });
  body.velocity_bc(left, 0, ramp(-1.0, 1e-6));
  Simulation sim(std::move(body), SimulationOptions{.damage = false});
  std::printf("particles %ld, bonds %ld, dt %.3e s\n", long(sim.particles()),
              long(sim.operators().bonds), sim.dt());
  for (int k = 0; k < 5; ++k) {
    sim.step(100);
    const Energies e = sim.energy();
    std::printf("t = %.3e s  kinetic %.4e  strain %.4e  work %.4e J\n", sim.time(), e.kinetic,
                e.strain, e.external_work);
  }
  return 0;
}
