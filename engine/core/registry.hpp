// A registry of named factories (the damage criteria, the bond laws): entries added at run
// time, looked up by name, one built in that cannot be replaced. Thread-safe.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "engine/core/types.hpp"

namespace lpm {

template <class T>
class Registry {
 public:
  using Factory = std::function<std::shared_ptr<const T>()>;
  // what: "damage criterion", ...; builtin: the entry that is always there.
  Registry(std::string what, std::string builtin, Factory factory)
      : what_(std::move(what)), builtin_(builtin) {
    factories_[std::move(builtin)] = std::move(factory);
  }
  void add(const std::string& name, Factory factory) {
    LPM_REQUIRE(name != builtin_, "the ", what_, " '", builtin_,
                "' is built in and cannot be replaced");
    LPM_REQUIRE(!name.empty() && factory, "a ", what_, " needs a name and a factory");
    std::lock_guard<std::mutex> lock(mutex_);
    factories_[name] = std::move(factory);
  }
  bool has(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return factories_.count(name) > 0;
  }
  std::vector<std::string> names() const {  // sorted
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> n;
    for (const auto& entry : factories_) n.push_back(entry.first);
    return n;
  }
  // "'a', 'b'": the names for a message.
  std::string listed() const {
    std::string s;
    for (const auto& n : names()) s += (s.empty() ? "'" : ", '") + n + "'";
    return s;
  }
  // The entry registered under name; throws lpm::Error naming the registered ones.
  std::shared_ptr<const T> make(const std::string& name) const {
    Factory factory;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = factories_.find(name);
      if (it != factories_.end()) factory = it->second;
    }
    if (!factory)
      throw Error(detail::concat("unknown ", what_, " '", name, "' (registered: ", listed(), ")"));
    auto made = factory();
    LPM_REQUIRE(made != nullptr, "the factory of ", what_, " '", name, "' returned none");
    return made;
  }

 private:
  std::string what_, builtin_;
  mutable std::mutex mutex_;
  std::map<std::string, Factory> factories_;
};

}  // namespace lpm
