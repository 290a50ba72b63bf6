#include "engine/model/particle_material.hpp"

#include <algorithm>
#include <limits>

namespace lpm {

ParticleMaterial sample_particle_material(const Body& body) {
  const Material& m = body.material();
  LPM_REQUIRE(m.can_damage(), "a material that varies by particle needs strength and G_f");
  const Lattice& lattice = body.lattice();
  const Index N = lattice.count();
  ParticleMaterial p;
  const double V = body.particle_volume();
  const Arr s_cells = m.strength_field ? cell_values(*m.strength_field, lattice, V) : Arr();
  const Arr g_cells =
      m.fracture_energy_field ? cell_values(*m.fracture_energy_field, lattice, V) : Arr();
  p.strength = s_cells.size() ? at_particles(s_cells, lattice) : Arr::Constant(N, *m.strength);
  p.fracture_energy =
      g_cells.size() ? at_particles(g_cells, lattice) : Arr::Constant(N, *m.fracture_energy);
  {
    const Index cells = std::max(s_cells.size(), g_cells.size());
    p.lch_min = std::numeric_limits<double>::infinity();
    p.lch_max = 0.0;
    for (Index c = 0; c < cells; ++c) {
      const double s = s_cells.size() ? s_cells[c] : *m.strength;
      const double g = g_cells.size() ? g_cells[c] : *m.fracture_energy;
      const double l = 2 * g * m.E / (s * s);
      if (s > 0 && g > 0 &&
          std::isfinite(l)) {  // a cell's bad value is refused below if a particle has it
        p.lch_min = std::min(p.lch_min, l);
        p.lch_max = std::max(p.lch_max, l);
      }
    }
  }
  for (Index I = 0; I < N; ++I) {
    LPM_REQUIRE(p.strength[I] > 0 && std::isfinite(p.strength[I]), "the strength field gives ",
                p.strength[I], " Pa at the particle at (",
                lattice.reference_position()[I * body.dim()], ", ",
                lattice.reference_position()[I * body.dim() + 1],
                "): a strength must be > 0 (a normal marginal with this CoV reaches 0; use "
                "marginal = 'lognormal' or 'weibull')");
    LPM_REQUIRE(p.fracture_energy[I] > 0 && std::isfinite(p.fracture_energy[I]),
                "the G_f field gives ", p.fracture_energy[I], " J/m^2 at the particle at (",
                lattice.reference_position()[I * body.dim()], ", ",
                lattice.reference_position()[I * body.dim() + 1],
                "): G_f must be > 0 (use marginal = 'lognormal' or 'weibull')");
  }
  p.lch = 2 * p.fracture_energy * m.E / p.strength.square();
  return p;
}

}  // namespace lpm
