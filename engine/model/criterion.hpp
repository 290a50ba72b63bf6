// The damage criterion: the equivalent stress whose running maximum is the history of Eq. 5
// (docs/theory.md §4). Rankine's <sigma_1> is the paper's and the default; another criterion
// is a class with equivalent() and a registration, and the stress/history pass
// (raise_history_from_f0) calls it without an edit. CONTRIBUTING.md, "a new damage
// criterion".
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/model/material.hpp"

namespace lpm {

class DamageCriterion {
 public:
  virtual ~DamageCriterion() = default;
  // The name it is registered and chosen under (SimulationOptions::damage_criterion).
  virtual std::string name() const = 0;
  // The equivalent stress of one particle's undamaged Eq. 18 stress s, Voigt order (2D xx,
  // yy, xy; 3D xx, yy, zz, yz, xz, xy). The history is max(sigma_t, equivalent), sigma_t
  // starting at 0, and the damage grows where it passes the strength.
  virtual double equivalent(const double* s, int dim) const = 0;
  // True for the built-in Rankine criterion only: the pass then takes its fused path (the 3D
  // eigenvalue only where q + 2p could raise the history), the same bits as equivalent().
  virtual bool is_rankine() const { return false; }
  // A criterion with parameters of the material (Mohr-Coulomb's f_c and phi) returns its
  // instance for that material, or throws lpm::Error naming what is missing; others
  // themselves.
  virtual std::shared_ptr<const DamageCriterion> for_material(const Material&) const {
    return nullptr;
  }
  // A criterion with a compressive-shear branch: which one governs stress s, 0 (tension) or 1
  // (compression-shear). A particle's branch is fixed when its history first passes the
  // strength, and picks its H_S (docs/theory.md §11).
  virtual bool has_compressive_branch() const { return false; }
  virtual int branch(const double* /*s*/, int /*dim*/) const { return 0; }
};

// Mohr-Coulomb with a tension cut-off (docs/theory.md §11): sigma_eq = max(sigma_1,
// (f_t / f_c)(m sigma_1 - sigma_3)), m = (1 + sin phi) / (1 - sin phi), with sigma_1 >= sigma_3
// the major and minor principal stresses (in 2D the in-plane ones with sigma_zz = 0, plane
// stress's). It is sigma_1 in uniaxial tension and f_t at f_c in uniaxial compression.
class MohrCoulombCriterion final : public DamageCriterion {
 public:
  MohrCoulombCriterion() = default;  // unconfigured: for_material gives the material's
  MohrCoulombCriterion(double tension_over_compression, double friction_angle_degrees);
  std::string name() const override { return "mohr_coulomb"; }
  double equivalent(const double* s, int dim) const override;
  std::shared_ptr<const DamageCriterion> for_material(const Material& m) const override;
  bool has_compressive_branch() const override { return true; }
  int branch(const double* s, int dim) const override;
  double m() const { return m_; }

 private:
  // The major and minor principal stresses of s.
  static void extremes(const double* s, int dim, double& major, double& minor);
  double ratio_ = 0.0, m_ = 0.0;  // f_t / f_c, (1 + sin phi) / (1 - sin phi)
  bool configured_ = false;
};

// Rankine: the largest principal stress (Eq. 5's argument in the paper).
class RankineCriterion final : public DamageCriterion {
 public:
  std::string name() const override { return "rankine"; }
  double equivalent(const double* s, int dim) const override;
  bool is_rankine() const override { return true; }
};

// The registry of criteria by name; "rankine" is always there. A registration under a name
// already taken replaces it (not "rankine": throws lpm::Error). Thread-safe.
using DamageCriterionFactory = std::function<std::shared_ptr<const DamageCriterion>()>;
void register_damage_criterion(const std::string& name, DamageCriterionFactory factory);
// The criterion registered under name; throws lpm::Error naming the registered ones.
std::shared_ptr<const DamageCriterion> make_damage_criterion(const std::string& name);
bool is_damage_criterion(const std::string& name);
std::string damage_criterion_names();  // "'rankine', ...", for a message

}  // namespace lpm
