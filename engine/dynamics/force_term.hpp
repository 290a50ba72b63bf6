// The step's force is the bonds' internal force (Eqs. 2-3, the forces phase) plus a list of
// terms, each a phase of its own after it: the tractions of the body's conditions today,
// contact next. A term says what it adds to the force, to the stable step's bound and to the
// energy balance, so that a new one needs no edit of the step (CONTRIBUTING.md, "a new force
// term").
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/core/types.hpp"
#include "engine/model/body.hpp"
#include "engine/model/boundary.hpp"
#include "engine/model/operators.hpp"

namespace lpm {

class ForceTerm {
 public:
  virtual ~ForceTerm() = default;
  // Its phase's name in the step (Simulation::phase_names).
  virtual std::string name() const = 0;
  // Adds its force at the step's midpoint, u_{m+1/2} and t_{m+1/2}, to F (dofs, this
  // process's rows). It runs before the corrector changes u and v; with damage_at =
  // "midpoint" the damage of the step is already updated then, so a term that throws leaves
  // u and v of the last completed step but not always its damage. A term's own state, if it
  // keeps any, is not in a checkpoint (SimulationState holds the bodies' only).
  virtual void add(const Vec& u_half, double t_half, Vec& F) = 0;
  // An upper bound of the largest eigenvalue of M^-1 times its stiffness (the Hessian of its
  // energy in u, or the largest secant stiffness it can take) [1/s^2]; 0 for a load that
  // does not depend on u. The stable step's bound adds it to the bonds' (Weyl's inequality:
  // lambda_max(A + B) <= lambda_max(A) + lambda_max(B) for symmetric A, B; docs/theory.md §6).
  // The whole body's: with a halo, the maximum over the processes is the caller's.
  virtual double stiffness_bound() const { return 0.0; }
  // Its potential energy at u [J], this process's share: the energy balance subtracts it
  // (Energies::potential). 0 for a load whose work the external work counts (tractions).
  virtual double energy(const Vec& /*u*/) const { return 0.0; }
};

// Builds a term for the simulation's body and operators, once, in the Simulation
// constructor (SimulationOptions::force_terms).
using ForceTermFactory =
    std::function<std::unique_ptr<ForceTerm>(const Body& body, const Operators& ops)>;

// The tractions of the body's conditions (TractionBC): f = traction(t_{m+1/2}) x the
// particle's area on each dof of its set. Their values are sampled with the velocities, in
// the boundary_values phase, and their work is external work (the boundary_work phase).
class Tractions final : public ForceTerm {
 public:
  Tractions(const std::vector<DofGroup>& groups, double area) : groups_(groups), area_(area) {}
  std::string name() const override { return "tractions"; }
  void add(const Vec& u_half, double t_half, Vec& F) override;

 private:
  const std::vector<DofGroup>& groups_;
  double area_;
};

}  // namespace lpm
