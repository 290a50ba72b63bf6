#include "engine/model/bond_law.hpp"

#include "engine/core/registry.hpp"

namespace lpm {

namespace {
Registry<BondLaw>& laws() {
  static Registry<BondLaw> r("bond law", "eq3",
                             [] { return std::make_shared<const Eq3BondLaw>(); });
  return r;
}
}  // namespace

void register_bond_law(const std::string& name, BondLawFactory factory) {
  laws().add(name, std::move(factory));
}
std::shared_ptr<const BondLaw> make_bond_law(const std::string& name) { return laws().make(name); }
bool is_bond_law(const std::string& name) { return laws().has(name); }
std::string bond_law_names() { return laws().listed(); }

}  // namespace lpm
