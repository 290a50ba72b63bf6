// The exponential local damage law of Eqs. 5-10. Its softening parameter H_S comes from the
// regularisation (engine/model/regularization.hpp: energy-consistent by default, or Eq. 10 with
// a characteristic length l*).
#pragma once
#include <cmath>

#include "engine/core/types.hpp"

namespace lpm {

// Eq. 10: H_S = H~ l* / (1 - H~ l*), H~ = sigma_U^2 / (2 G_f E); and its inverse.
inline double H_S_from_lstar(double strength, double fracture_energy, double E, double lstar) {
  const double Ht = strength * strength / (2 * fracture_energy * E);
  return Ht * lstar / (1 - Ht * lstar);
}
inline double lstar_from_H_S(double strength, double fracture_energy, double E, double H_S) {
  const double Ht = strength * strength / (2 * fracture_energy * E);
  return H_S / (Ht * (1 + H_S));
}

class DamageLaw {
 public:
  // Throws lpm::Error when l* >= 2 G_f E / sigma_U^2 (H_S would be negative, Eq. 10),
  // printing both numbers.
  DamageLaw(double strength, double fracture_energy, double E, double lstar);
  // Eq. 5 with a given softening parameter H_S > 0.
  static DamageLaw with_H_S(double strength, double H_S);

  double strength() const { return strength_; }
  double H_S() const { return H_S_; }  // Eq. 10
  static double max_length(double strength, double fracture_energy, double E) {
    return 2.0 * fracture_energy * E / (strength * strength);
  }

  // Eq. 5 for a particle of its own strength and H_S (a material that varies by particle).
  static double damage_at(double sigma_t, double strength, double H_S) {
    if (!(sigma_t > strength)) return 0.0;
    return 1.0 - strength / sigma_t * std::exp(-2 * H_S * (sigma_t - strength) / strength);
  }
  // Its inverse: the history that gives damage D (+inf for D = 1).
  static double history_at(double D, double strength, double H_S);

  // Eq. 5 for one history value sigma_t = max over time of the equivalent stress.
  double damage(double sigma_t) const;
  // Eq. 5 with another softening parameter (a particle's own, regularization "isotropic").
  double damage(double sigma_t, double H_S) const;
  // Element-wise Eq. 5 over a chunk.
  void damage(const Eigen::Ref<const Arr>& sigma_t, Eigen::Ref<Arr> D) const;
  // The history value that gives damage D (inverse of Eq. 5; +inf for D = 1), so that a
  // damage field set by the user is kept by later updates instead of healing.
  double history_for(double D) const;
  // The same with another softening parameter (a particle's own).
  double history_for(double D, double H_S) const;

 private:
  DamageLaw() = default;
  double strength_ = 0.0, H_S_ = 0.0;
};

}  // namespace lpm
