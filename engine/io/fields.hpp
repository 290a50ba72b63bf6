// Named particle fields of a simulation (sim:get, output frames, snapshots), particle-major.
#pragma once
#include <string>
#include <vector>

#include "engine/dynamics/simulation.hpp"

namespace lpm {

// A whole-body field (width values per particle) from the simulation's own: the same vector
// serially; gathered from every owner in a distributed run (collective: every process).
Vec whole_field(const Simulation& sim, const Vec& local, int width);
// The same on rank 0 alone, empty elsewhere (what rank 0 alone uses: a picture).
Vec root_field(const Simulation& sim, const Vec& local, int width);
// This process's entries of a whole-body field (no communication).
Vec part_field(const Simulation& sim, const Vec& whole, int width);
// The whole body's index of this process's particle `local` (itself serially), for messages.
inline Index whole_index(const Simulation& sim, Index local) {
  return sim.halo() ? sim.halo()->global_index(local) : local;
}
// Particles of the whole body (the part's owned and ghost count are not it).
Index whole_particles(const Simulation& sim);

// Each particle's strength or G_f ("strength", "Gf") of this process's particles: a random
// field's values, or the uniform material's everywhere. Throws lpm::Error without one.
Vec material_values(const Simulation& sim, const std::string& name);

// Every name sim:get knows, in documentation order.
const std::vector<std::string>& field_names();
// Values per particle (dim for vectors, 1 for damage, 3 or 6 for stress); 0 if unknown.
int field_width(const std::string& name, int dim);
// The field, computed on demand when stale. Throws lpm::Error for an unknown name.
Vec field_values(Simulation& sim, const std::string& name);
// The same for this process's part only (owned particles and ghosts; the whole body
// serially), without gathering.
Vec own_field_values(Simulation& sim, const std::string& name);

// Component names of a field for snapshots: "x", "y"[, "z"], "magnitude" for vectors; the
// Voigt names, "max_principal" and "mises" for stress; none for damage.
std::vector<std::string> component_names(const std::string& name, int dim);
std::string default_component(const std::string& name);
// One scalar per particle: the component of the field. Throws lpm::Error naming the valid
// components when the component is unknown.
Vec scalar_field(Simulation& sim, const std::string& name, const std::string& component);
// The same on this process's particles only (owned and ghosts), without gathering.
Vec part_scalar_field(Simulation& sim, const std::string& name, const std::string& component);

}  // namespace lpm
