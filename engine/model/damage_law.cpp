#include "engine/model/damage_law.hpp"

#include <cmath>
#include <limits>

namespace lpm {

DamageLaw::DamageLaw(double strength, double fracture_energy, double E, double lstar)
    : strength_(strength) {
  LPM_REQUIRE(strength > 0 && fracture_energy > 0 && E > 0 && lstar > 0,
              "damage law needs strength, Gf, E and l* > 0");
  const double limit = max_length(strength, fracture_energy, E);
  // Eq. 10: H_S > 0 requires l* < 1 / H~ = 2 Gf E / sigma_U^2.
  LPM_REQUIRE(lstar < limit, "l* = ", lstar,
              " m is too large for "
              "the damage law: it must be < 2 Gf E / strength^2 = ", limit,
              " m (Eq. 10; H_S would be negative)");
  H_S_ = H_S_from_lstar(strength, fracture_energy, E, lstar);
}

DamageLaw DamageLaw::with_H_S(double strength, double H_S) {
  LPM_REQUIRE(std::isfinite(strength) && strength > 0, "damage law needs a strength > 0");
  LPM_REQUIRE(std::isfinite(H_S) && H_S > 0, "H_S = ", H_S, " must be > 0 (Eq. 5)");
  DamageLaw law;
  law.strength_ = strength;
  law.H_S_ = H_S;
  return law;
}

double DamageLaw::damage(double sigma_t) const { return damage(sigma_t, H_S_); }

double DamageLaw::damage(double sigma_t, double H_S) const {
  return damage_at(sigma_t, strength_, H_S);
}

void DamageLaw::damage(const Eigen::Ref<const Arr>& sigma_t, Eigen::Ref<Arr> D) const {
  // The scalar form element by element, so that the step's incremental update (which calls
  // it per particle) and a whole-field update agree bit for bit.
  LPM_ASSERT(D.size() == sigma_t.size());
  for (Index i = 0; i < sigma_t.size(); ++i) D[i] = damage(sigma_t[i]);
}

double DamageLaw::history_for(double D) const { return history_for(D, H_S_); }

double DamageLaw::history_for(double D, double H_S) const { return history_at(D, strength_, H_S); }

double DamageLaw::history_at(double D, double strength, double H_S) {
  if (D <= 0) return 0.0;
  if (D >= 1) return std::numeric_limits<double>::infinity();
  double lo = strength, hi = 2 * strength;
  while (damage_at(hi, strength, H_S) < D) hi *= 2;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (damage_at(mid, strength, H_S) < D ? lo : hi) = mid;
  }
  return hi;
}

}  // namespace lpm
