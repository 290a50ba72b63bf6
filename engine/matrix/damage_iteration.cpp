#include "engine/matrix/damage_iteration.hpp"

#include <algorithm>
#include <cmath>

#include "engine/model/stress.hpp"

namespace lpm {

DamageIteration::DamageIteration(const Operators& ops, const DamageLaw& law,
                                 const QuasiStaticOptions& options, const Halo* halo)
    : ops_(ops),
      law_(law),
      options_(options),
      halo_(halo),
      force_(ops),
      f0_(ops.bonds),
      sigma_(ops.voigt * ops.particles),
      sigma1_(ops.particles),
      D_(Arr::Zero(ops.particles)),
      history_(Arr::Zero(ops.particles)),
      D_work_(ops.particles),
      D_new_(ops.particles),
      trial_(Arr::Zero(ops.particles)) {
  LPM_REQUIRE(options_.max_iterations >= 1, "max_iterations = ", options_.max_iterations,
              " must be >= 1");
  LPM_REQUIRE(options_.damage_tolerance >= 0, "damage_tolerance = ", options_.damage_tolerance,
              " must be >= 0");
  if (halo_) force_.set_halo(halo_);  // the ghosts' non-local sums from their owners
}

void DamageIteration::set_damage(const Arr& D) {
  LPM_REQUIRE(D.size() == ops_.particles, "damage has ", D.size(), " entries, expected ",
              ops_.particles);
  const double bad = (D >= 0.0).all() && (D <= 1.0).all() ? 0.0 : 1.0;
  LPM_REQUIRE((halo_ ? halo_->max(bad) : bad) == 0.0, "damage values must lie in [0, 1]");
  D_ = D;
  for (Index i = 0; i < D.size(); ++i) history_[i] = std::max(history_[i], law_.history_for(D[i]));
}

double DamageIteration::max_damage() const {
  const Index b = halo_ ? halo_->owned_begin() : 0, e = halo_ ? halo_->owned_end() : ops_.particles;
  const double m = D_.segment(b, e - b).maxCoeff();
  return halo_ ? halo_->max(m) : m;
}

double DamageIteration::raise(const Vec& u) {
  force_.undamaged_bond_forces(u, f0_);
  particle_stress(ops_, f0_, sigma_);
  max_principal(sigma_, ops_.dim, ops_.particles, sigma1_);
  trial_ = history_.max(sigma1_.max(0.0));
  law_.damage(trial_, D_new_);
  D_new_ = D_new_.max(D_);  // irreversible: never below the damage of the last load step
  if (halo_) halo_->update_ghosts(D_new_.data(), 1);
  const Index b = halo_ ? halo_->owned_begin() : 0, e = halo_ ? halo_->owned_end() : ops_.particles;
  double change = 0.0;
  for (Index p = b; p < e; ++p) change = std::max(change, std::abs(D_new_[p] - D_work_[p]));
  return halo_ ? halo_->max(change) : change;
}

}  // namespace lpm
