// A body: the lattice of particles, its material and model, and the boundary conditions
// on its particle sets. Everything a Simulation is built from.
#pragma once
#include <vector>

#include "engine/model/boundary.hpp"
#include "engine/model/lattice.hpp"
#include "engine/model/material.hpp"

namespace lpm {

class Body {
 public:
  // thickness is t_h in 2D (ignored in 3D). Throws lpm::Error on invalid input.
  Body(Lattice lattice, Material material, Model model, double thickness = 1.0);

  Lattice& lattice() { return lattice_; }
  const Lattice& lattice() const { return lattice_; }
  const Material& material() const { return material_; }
  Model model() const { return model_; }
  int dim() const { return lattice_.dim(); }
  double spacing() const { return lattice_.spacing(); }
  double thickness() const { return thickness_; }
  // Particle volume V = Dp^2 t (2D) or Dp^3 (3D); every particle has mass rho V.
  double particle_volume() const;
  // The area a particle carries for tractions and reactions: Dp t (2D) or Dp^2 (3D).
  double particle_area() const;

  // Prescribed velocity component on a set (overrides an earlier one on the same dofs).
  void velocity_bc(SetId set, int axis, TimeFunction velocity);
  void fix(SetId set, int axis) { velocity_bc(set, axis, TimeFunction(0.0)); }
  void traction_bc(SetId set, int axis, TimeFunction traction);

  const std::vector<VelocityBC>& velocity_bcs() const { return velocity_bcs_; }
  const std::vector<TractionBC>& traction_bcs() const { return traction_bcs_; }

  // A no-damage (elastic) zone: the particles of the set never damage (D stays 0), e.g.
  // the rows that carry prescribed velocities, which otherwise fail at moderate rates.
  // Their bonds to damaged neighbours still weaken, by the neighbour's half of D_IJ.
  void no_damage(SetId set);
  const std::vector<SetId>& no_damage_sets() const { return no_damage_sets_; }

 private:
  void check_set_and_axis(SetId set, int axis) const;
  Lattice lattice_;
  Material material_;
  Model model_;
  double thickness_;
  std::vector<VelocityBC> velocity_bcs_;
  std::vector<TractionBC> traction_bcs_;
  std::vector<SetId> no_damage_sets_;
};

}  // namespace lpm
