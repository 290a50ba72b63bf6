// The damage iteration of a quasi-static load step, one for the serial solver
// (QuasiStaticSolver, CHOLMOD) and the distributed one (PartQuasiStaticSolver, PETSc KSP):
// solve at the damage D, the Rankine history at that solution (the undamaged stress of Eq. 18,
// as the dynamic solver forms it), Eq. 5, never below the damage of the last load step, until
// max |D_new - D| <= damage_tolerance. The state kept is the last solve's (u, D), in exact
// equilibrium, so its reactions are those of the damage reported.
#pragma once
#include "engine/core/halo.hpp"
#include "engine/model/band_cell.hpp"
#include "engine/model/damage_law.hpp"
#include "engine/model/forces.hpp"
#include "engine/model/operators.hpp"

namespace lpm {

struct QuasiStaticOptions {
  int max_iterations = 50;         // solves per load step
  double damage_tolerance = 1e-6;  // max |D_new - D_old| that ends a step
};

class DamageIteration {
 public:
  // ops and law (and halo, oriented) must outlive it. With a halo, ops is a part's: the
  // ghosts' damage is their owners' (a ghost's stress is partial), and changes and maxima are
  // over every process (each call is then collective). With oriented (regularization
  // "isotropic", docs/theory.md §5), a particle's crack normal is fixed when its history first
  // passes the strength in a load step, from the principal direction of the step's final
  // stress, and its Eq. 5 takes that normal's H_S; within the step's iterations a particle
  // without one takes its current stress's. Throws lpm::Error for bad options.
  DamageIteration(const Operators& ops, const DamageLaw& law, const QuasiStaticOptions& options,
                  const Halo* halo = nullptr, const OrientedH_S* oriented = nullptr);

  // The crack normals a run has fixed (dim per particle, zero for none: Simulation's
  // crack_normal()); with oriented, each such particle's H_S follows. Set before set_damage.
  void set_crack_normals(const Vec& normals);
  const Vec& crack_normals() const { return normal_; }

  // D in [0, 1] (refused on every process when any process's is not), the history raised to
  // the value that gives it (Eq. 5 inverted), so that the next step keeps it.
  void set_damage(const Arr& D);
  const Arr& damage() const { return D_; }
  const Arr& history() const { return history_; }
  double max_damage() const;  // over the owned particles of every process

  struct Result {
    int iterations = 0;
    double damage_change = 0.0;  // of the last iteration
    bool converged = false;
  };
  // A load step's report (LoadStepReport, PartLoadStep) from its result and max_damage().
  template <class Report>
  void report(const Result& r, Report& out) const {
    out.iterations = r.iterations;
    out.damage_change = r.damage_change;
    out.converged = r.converged;
    out.max_damage = max_damage();
  }
  // One load step: solve(D) solves at damage D and returns the displacement (the caller
  // keeps the rest of its solution); it may throw (an interrupt) and leaves this unchanged.
  template <class Solve>
  Result step(Solve&& solve) {
    Result r;
    D_work_ = D_;
    for (int it = 1; it <= options_.max_iterations; ++it) {
      const Vec& u = solve(static_cast<const Arr&>(D_work_));
      r.iterations = it;
      r.damage_change = raise(u);
      if (r.damage_change <= options_.damage_tolerance) {
        r.converged = true;
        break;
      }
      D_work_ = D_new_;
    }
    history_ = trial_;
    D_ = D_work_;
    if (oriented_) fix_new_normals();
    return r;
  }

 private:
  // trial = max(history, <sigma_1(u)>), D_new = max(Eq. 5 of it, D): returns max |D_new - D_work|.
  double raise(const Vec& u);

  // With oriented: the normals of the particles that passed the strength in this step's last
  // raise and had none, and their H_S, kept when the step ends.
  void fix_new_normals();
  bool has_normal(Index p) const;

  const Operators& ops_;
  const DamageLaw& law_;
  QuasiStaticOptions options_;
  const Halo* halo_;
  const OrientedH_S* oriented_;
  InternalForce force_;
  Vec f0_, sigma_;
  Arr sigma1_, D_, history_, D_work_, D_new_, trial_;
  Vec normal_, normal_trial_;  // oriented: fixed normals; this raise's for those without
  Arr H_, H_trial_;            // their H_S
};

}  // namespace lpm
