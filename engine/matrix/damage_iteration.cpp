#include "engine/matrix/damage_iteration.hpp"

#include <algorithm>
#include <cmath>

#include "engine/model/stress.hpp"

namespace lpm {

DamageIteration::DamageIteration(const Operators& ops, const DamageLaw& law,
                                 const QuasiStaticOptions& options, const Halo* halo,
                                 const OrientedH_S* oriented)
    : ops_(ops),
      law_(law),
      options_(options),
      halo_(halo),
      oriented_(oriented),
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
  if (oriented_) {
    normal_ = Vec::Zero(ops.particles * ops.dim);
    normal_trial_ = Vec::Zero(ops.particles * ops.dim);
    H_ = Arr::Zero(ops.particles);
    H_trial_ = Arr::Zero(ops.particles);
  }
}

bool DamageIteration::has_normal(Index p) const {
  for (int c = 0; c < ops_.dim; ++c)
    if (normal_[p * ops_.dim + c] != 0) return true;
  return false;
}

void DamageIteration::set_crack_normals(const Vec& normals) {
  LPM_REQUIRE(normals.size() == ops_.particles * ops_.dim, "crack normals have ", normals.size(),
              " entries, expected ", ops_.particles * ops_.dim);
  if (!oriented_) return;  // one H_S for all: the normals change nothing
  normal_ = normals;
  for (Index p = 0; p < ops_.particles; ++p)
    H_[p] = has_normal(p) ? (*oriented_)(&normal_[p * ops_.dim]) : 0.0;
}

void DamageIteration::fix_new_normals() {
  const Index b = halo_ ? halo_->owned_begin() : 0, e = halo_ ? halo_->owned_end() : ops_.particles;
  for (Index p = b; p < e; ++p) {
    if (!(trial_[p] > law_.strength()) || has_normal(p)) continue;
    normal_.segment(p * ops_.dim, ops_.dim) = normal_trial_.segment(p * ops_.dim, ops_.dim);
    H_[p] = H_trial_[p];
  }
}

void DamageIteration::set_damage(const Arr& D) {
  LPM_REQUIRE(D.size() == ops_.particles, "damage has ", D.size(), " entries, expected ",
              ops_.particles);
  const double bad = (D >= 0.0).all() && (D <= 1.0).all() ? 0.0 : 1.0;
  LPM_REQUIRE((halo_ ? halo_->max(bad) : bad) == 0.0, "damage values must lie in [0, 1]");
  D_ = D;
  for (Index i = 0; i < D.size(); ++i) {
    const double h =
        oriented_ && has_normal(i) ? law_.history_for(D[i], H_[i]) : law_.history_for(D[i]);
    history_[i] = std::max(history_[i], h);
  }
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
  if (!oriented_) {
    law_.damage(trial_, D_new_);
  } else {
    const Index b = halo_ ? halo_->owned_begin() : 0,
                e = halo_ ? halo_->owned_end() : ops_.particles;
    const Index N = ops_.particles;
    for (Index p = 0; p < N; ++p) {
      double H = law_.H_S();  // a ghost's D is its owner's (below)
      if (p >= b && p < e && trial_[p] > law_.strength()) {
        if (has_normal(p)) {
          H = H_[p];
        } else {
          double s[6];
          for (int c = 0; c < ops_.voigt; ++c) s[c] = sigma_[c * N + p];
          double* n = &normal_trial_[p * ops_.dim];
          principal_direction(s, ops_.dim, n);
          H = H_trial_[p] = (*oriented_)(n);
        }
      }
      D_new_[p] = law_.damage(trial_[p], H);
    }
  }
  D_new_ = D_new_.max(D_);  // irreversible: never below the damage of the last load step
  if (halo_) halo_->update_ghosts(D_new_.data(), 1);
  const Index b = halo_ ? halo_->owned_begin() : 0, e = halo_ ? halo_->owned_end() : ops_.particles;
  double change = 0.0;
  for (Index p = b; p < e; ++p) change = std::max(change, std::abs(D_new_[p] - D_work_[p]));
  return halo_ ? halo_->max(change) : change;
}

}  // namespace lpm
