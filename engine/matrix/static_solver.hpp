// Static solves of the elastic model in matrix form (stiffness.hpp): K(D) u = f_ext with
// prescribed displacement components eliminated, by CHOLMOD, and a quasi-static loading mode
// in which damage (Eqs. 5, 18) is updated between solves.
//
// Elimination, not penalty: with the dofs split into free (f) and prescribed (c),
//   K_ff u_f = f_f - K_fc u_c,   reactions r_c = K_cf u_f + K_cc u_c - f_c,
// which is exact (a penalty would perturb the solution by ~1/penalty and wreck cond(K)).
// K_ff is positive definite exactly when the prescribed dofs fix every rigid motion and no
// part of the body is loose; otherwise the solve throws lpm::Error naming the cause.
//
// The API is plain data so that a Lua binding maps one-to-one onto it, e.g.
//   sim:solve_static{ displacements = {{set = left, axis = "x", value = 0}, ...},
//                     tractions = {{set = right, axis = "x", value = 1e6}} }
// resolves each set to its particle list and calls solve_static(sim.body(),
// sim.operators(), problem, sim.damage()).
#pragma once
#include <memory>
#include <vector>

#include "engine/matrix/cholesky.hpp"
#include "engine/matrix/damage_iteration.hpp"
#include "engine/model/body.hpp"
#include "engine/model/damage_law.hpp"
#include "engine/model/operators.hpp"

namespace lpm {

// A prescribed displacement component [m] on a list of particles: one value for all, or one
// per particle (same order). A later entry overrides an earlier one on the same dof.
struct DirichletDofs {
  std::vector<Index> particles;
  int axis = 0;
  double value = 0.0;
  std::vector<double> values;  // per particle; used instead of value when not empty
};

// A traction component [Pa] on a list of particles: force per particle = value x
// Body::particle_area(), as TractionBC in the dynamic solver. Tractions add up.
struct Traction {
  std::vector<Index> particles;
  int axis = 0;
  double value = 0.0;
};

struct StaticProblem {
  std::vector<DirichletDofs> displacements;
  std::vector<Traction> tractions;
  Vec forces;  // optional external force per dof [N] (particle-major), added to the tractions
};

struct StaticSolution {
  Vec displacement;                // all dofs, particle-major
  std::vector<Index> constrained;  // the prescribed dofs, ascending
  // Force the supports apply at each prescribed dof (same order): K u - f_ext [N], so that
  // f_ext + reactions + F_internal = 0 there.
  Vec reactions;
  // Sum of the reactions over the dofs of each DirichletDofs entry (problem order) [N].
  std::vector<double> reaction_totals;
  double residual = 0.0;  // |K_ff u_f - rhs_f| / |rhs_f| of the solve (round-off)
};

// The prescribed dofs of a problem with their values, and the external force vector.
struct Constraints {
  std::vector<Index> dofs;  // ascending, unique
  Vec values;               // prescribed displacement per dof
  std::vector<int> owner;   // index of the DirichletDofs entry each dof came from
};
Constraints constraints_of(const StaticProblem& problem, const Body& body);
Vec external_force(const StaticProblem& problem, const Body& body);

// Factorises K_ff(D) for a fixed set of prescribed dofs; the symbolic analysis is reused for
// new damage fields and the factor for new prescribed values and loads. Keeps references to
// body and ops, which must outlive it (as QuasiStaticSolver's, and its damage law's).
class StaticSolver {
 public:
  // Throws lpm::Error when the prescribed dofs leave a rigid motion free (fewer than 3 in 2D
  // or 6 in 3D independent rigid modes fixed), naming the free ones.
  StaticSolver(const Body& body, const Operators& ops, std::vector<Index> constrained_dofs);

  // Assembles K(D) and factorises K_ff (nothing to do when D equals the last one). Throws
  // lpm::Error when K_ff is singular (CHOLMOD: not positive definite, or a round-off-sized pivot),
  // naming the dof where it failed.
  void set_damage(const Arr& D);
  // Solves for prescribed values (one per constrained dof) and f_ext (all dofs).
  StaticSolution solve(const Vec& prescribed, const Vec& f_ext) const;

  const SpMat& stiffness() const { return K_; }
  const std::vector<Index>& constrained() const { return constrained_; }

 private:
  const Body& body_;
  const Operators& ops_;
  std::vector<Index> constrained_, free_;
  std::vector<Index> free_index_;  // dof -> position among free dofs, or -1
  Arr damage_;                     // of the current factorisation
  SpMat K_, Kff_;
  CholeskyFactor factor_;
};

// One elastic solve of a problem at a frozen damage field (empty D: undamaged).
StaticSolution solve_static(const Body& body, const Operators& ops, const StaticProblem& problem,
                            const Arr& D = Arr());

// Quasi-static loading with damage: at each load step the prescribed values and loads are
// the problem's times a load factor, and the step iterates
//   solve K(D) u = f  ->  undamaged stress of u (Eq. 18)  ->  Rankine <sigma_1>
//   ->  D_new = max(Eq. 5(max(history, <sigma_1>)), D of the previous step)
// until max |D_new - D| <= damage_tolerance, or max_iterations solves (then the report says
// converged = false). The history (the max of <sigma_1> over load steps, Eq. 5's sigma_t) is
// raised only by the final iterate of a step, so an overshooting iterate leaves no damage
// behind, and damage never decreases. The state kept at the end of a step is the last
// solve's (u, D): in exact equilibrium, its reactions those of the damage reported; Eq. 5 of
// its stress differs from D by at most damage_change. Under load control past the peak
// there may be no equilibrium, and the step then ends unconverged.
struct LoadStepReport {
  double load_factor = 0.0;
  int iterations = 0;          // solves made in this step
  double damage_change = 0.0;  // max |D_new - D_old| of the last iteration
  bool converged = false;
  double max_damage = 0.0;
  StaticSolution solution;  // at the final damage of the step
};

class QuasiStaticSolver {
 public:
  // oriented: regularization "isotropic" (DamageIteration); it must outlive this.
  QuasiStaticSolver(const Body& body, const Operators& ops, const DamageLaw& law,
                    StaticProblem problem, QuasiStaticOptions options = {},
                    const OrientedH_S* oriented = nullptr);
  ~QuasiStaticSolver();

  // Initial damage (e.g. from a dynamic run); the history is set to the value that gives it.
  void set_damage(const Arr& D);
  // The crack normals fixed so far ("isotropic"; DamageIteration::set_crack_normals).
  void set_crack_normals(const Vec& normals) { damage_.set_crack_normals(normals); }
  const Vec& crack_normals() const { return damage_.crack_normals(); }
  LoadStepReport step(double load_factor);

  const Arr& damage() const { return damage_.damage(); }
  // sigma_t of Eq. 5 per particle [Pa]; Eq. 5 of it is damage() up to the last step's
  // damage_change.
  const Arr& history() const { return damage_.history(); }
  const Vec& displacement() const { return u_; }

 private:
  StaticProblem problem_;
  Constraints constraints_;
  Vec f_ext_;
  StaticSolver solver_;
  DamageIteration damage_;
  Vec u_;
};

}  // namespace lpm
