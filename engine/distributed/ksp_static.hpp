// Static solves of a distributed body with PETSc KSP (docs/ARCHITECTURE.md, "Distributed
// runs"): the problem of static_solver.hpp, K(D) u = f_ext with prescribed components, on a
// process's part. Each process adds the stiffness of what it owns (the bonds whose first end
// it owns, the non-local term of its owned particles: K = H^T W H of stiffness.hpp with W
// restricted to them) into one PETSc MPIAIJ matrix over the whole body's dofs, rows owned as
// the particles are; the prescribed dofs are eliminated symmetrically (MatZeroRowsColumns,
// exact like the serial elimination), and the system is solved by a direct LU in MUMPS
// (PETSc's, when it has it; otherwise CG with algebraic multigrid to 1e-12). PETSC_OPTIONS
// (-ksp_type, -pc_type, ...) overrides the choice.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "engine/distributed/petsc_halo.hpp"
#include "engine/matrix/static_solver.hpp"

namespace lpm {

struct PartStaticSolution {
  Vec displacement;  // the part's dofs (owned, and ghosts from their owners), particle-major
  std::vector<double> reaction_totals;  // per displacement entry, over every process [N]
  double residual = 0.0;                // |K_ff u_f - rhs_f| / |rhs_f| over the whole body
  Index constrained = 0;                // prescribed dofs over every process
  std::string method;                   // e.g. "preonly + lu (mumps)"
};

// ops must hold the CSR B (Simulation::operators()); problem's particles are the part's
// (owned) local indices, D the part's damage. Collective over the halo's communicator.
PartStaticSolution solve_static_part(const Body& part, const Operators& ops, const PetscHalo& halo,
                                     const StaticProblem& problem, const Arr& D);

// Quasi-static loading with damage on the parts (QuasiStaticSolver's iteration, static_solver.hpp):
// each iteration a KSP solve at the current damage, the undamaged stress of Eq. 18 at its u
// (the non-local sums completed across processes), Rankine <sigma_1>, Eq. 5 on the owned
// particles, the ghosts' damage from their owners, and the largest change over processes.
struct PartLoadStep {
  double load_factor = 0.0;
  int iterations = 0;
  double damage_change = 0.0;
  bool converged = false;
  double max_damage = 0.0;  // over every process
  PartStaticSolution solution;
};

class PartQuasiStaticSolver {
 public:
  // ops (with the CSR B), halo and law must outlive it; problem's particles are the part's.
  // oriented: regularization "isotropic" (DamageIteration); it must outlive this.
  PartQuasiStaticSolver(const Body& part, const Operators& ops, const PetscHalo& halo,
                        const DamageLaw& law, StaticProblem problem,
                        QuasiStaticOptions options = {}, const OrientedH_S* oriented = nullptr);
  ~PartQuasiStaticSolver();
  // The part's damage (ghosts too; collective: refused on every process when any part's is
  // not in [0, 1]); the history follows it.
  void set_damage(const Arr& D);
  // The part's crack normals ("isotropic"; DamageIteration::set_crack_normals).
  void set_crack_normals(const Vec& normals) { damage_.set_crack_normals(normals); }
  const Vec& crack_normals() const { return damage_.crack_normals(); }
  PartLoadStep step(double load_factor);
  const Arr& damage() const { return damage_.damage(); }
  const Vec& displacement() const { return u_; }

 private:
  const Body& part_;
  const Operators& ops_;
  const PetscHalo& halo_;
  StaticProblem problem_;
  DamageIteration damage_;
  Vec u_;
};

}  // namespace lpm
