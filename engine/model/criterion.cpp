#include "engine/model/criterion.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/registry.hpp"
#include "engine/model/stress.hpp"

namespace lpm {

double RankineCriterion::equivalent(const double* s, int dim) const {
  return largest_principal(s, dim);
}

MohrCoulombCriterion::MohrCoulombCriterion(double ratio, double phi_degrees)
    : ratio_(ratio), configured_(true) {
  const double s = std::sin(phi_degrees * M_PI / 180.0);
  m_ = (1 + s) / (1 - s);
}

void MohrCoulombCriterion::extremes(const double* s, int dim, double& major, double& minor) {
  if (dim == 2) {
    const double c = 0.5 * (s[0] + s[1]), r = std::hypot(0.5 * (s[0] - s[1]), s[2]);
    major = std::max(c + r, 0.0);  // sigma_zz = 0 is the third principal stress
    minor = std::min(c - r, 0.0);
    return;
  }
  double v[3];
  principal_values_3d(s, v);  // descending
  major = v[0];
  minor = v[2];
}

double MohrCoulombCriterion::equivalent(const double* s, int dim) const {
  LPM_REQUIRE(configured_, "mohr_coulomb needs the material's compressive_strength");
  double major, minor;
  extremes(s, dim, major, minor);
  return std::max(major, ratio_ * (m_ * major - minor));
}

int MohrCoulombCriterion::branch(const double* s, int dim) const {
  double major, minor;
  extremes(s, dim, major, minor);
  return ratio_ * (m_ * major - minor) > major ? 1 : 0;
}

std::shared_ptr<const DamageCriterion> MohrCoulombCriterion::for_material(const Material& m) const {
  LPM_REQUIRE(m.strength && m.compressive_strength,
              "damage_criterion = 'mohr_coulomb' needs the material's compressive_strength "
              "(and strength)");
  LPM_REQUIRE(m.friction_angle,
              "damage_criterion = 'mohr_coulomb' needs the material's "
              "friction_angle (degrees)");
  LPM_REQUIRE(m.compressive_fracture_energy,
              "damage_criterion = 'mohr_coulomb' needs the material's Gc, the fracture energy of "
              "its compressive-shear branch");
  return std::make_shared<const MohrCoulombCriterion>(*m.strength / *m.compressive_strength,
                                                      *m.friction_angle);
}

namespace {
Registry<DamageCriterion>& criteria() {
  static Registry<DamageCriterion>& r = []() -> Registry<DamageCriterion>& {
    static Registry<DamageCriterion> reg("damage criterion", "rankine",
                                         [] { return std::make_shared<const RankineCriterion>(); });
    reg.add("mohr_coulomb", [] { return std::make_shared<const MohrCoulombCriterion>(); });
    return reg;
  }();
  return r;
}
}  // namespace

void register_damage_criterion(const std::string& name, DamageCriterionFactory factory) {
  criteria().add(name, std::move(factory));
}
std::string damage_criterion_names() { return criteria().listed(); }
bool is_damage_criterion(const std::string& name) { return criteria().has(name); }
std::shared_ptr<const DamageCriterion> make_damage_criterion(const std::string& name) {
  return criteria().make(name);
}

}  // namespace lpm
