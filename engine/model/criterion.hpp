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
