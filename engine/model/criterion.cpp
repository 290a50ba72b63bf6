#include "engine/model/criterion.hpp"

#include "engine/core/registry.hpp"
#include "engine/model/stress.hpp"

namespace lpm {

double RankineCriterion::equivalent(const double* s, int dim) const {
  return largest_principal(s, dim);
}

namespace {
Registry<DamageCriterion>& criteria() {
  static Registry<DamageCriterion> r("damage criterion", "rankine",
                                     [] { return std::make_shared<const RankineCriterion>(); });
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
