#include "engine/model/criterion.hpp"

#include <map>
#include <mutex>

#include "engine/core/types.hpp"
#include "engine/model/stress.hpp"

namespace lpm {

double RankineCriterion::equivalent(const double* s, int dim) const {
  return largest_principal(s, dim);
}

namespace {
struct Registry {
  std::mutex mutex;
  std::map<std::string, DamageCriterionFactory> factories{
      {"rankine", [] { return std::make_shared<const RankineCriterion>(); }}};
};
Registry& registry() {
  static Registry r;
  return r;
}
}  // namespace

void register_damage_criterion(const std::string& name, DamageCriterionFactory factory) {
  LPM_REQUIRE(name != "rankine",
              "the damage criterion 'rankine' is built in and cannot be replaced");
  LPM_REQUIRE(!name.empty() && factory, "a damage criterion needs a name and a factory");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.factories[name] = std::move(factory);
}

std::vector<std::string> damage_criterion_names() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& [name, factory] : r.factories) names.push_back(name);
  return names;
}

bool is_damage_criterion(const std::string& name) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.factories.count(name) > 0;
}

std::shared_ptr<const DamageCriterion> make_damage_criterion(const std::string& name) {
  DamageCriterionFactory factory;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    auto it = r.factories.find(name);
    if (it != r.factories.end()) factory = it->second;
  }
  if (!factory) {
    std::string known;
    for (const auto& n : damage_criterion_names()) known += (known.empty() ? "'" : ", '") + n + "'";
    throw Error(detail::concat("unknown damage criterion '", name, "' (registered: ", known, ")"));
  }
  auto c = factory();
  LPM_REQUIRE(c != nullptr, "the factory of damage criterion '", name, "' returned none");
  return c;
}

}  // namespace lpm
