#include "engine/model/h_s_cache.hpp"

#include <map>
#include <mutex>

#include "engine/core/interrupt.hpp"
#include "engine/model/regularization.hpp"

namespace lpm {

double cached_energy_H_S(const Material& m, Model model, double spacing,
                         const std::array<int, 3>& normal) {
  using Key = std::array<double, 9>;
  static std::mutex mutex;
  static std::map<Key, double> cache;
  const Key key{m.E,
                m.nu,
                *m.strength,
                *m.fracture_energy,
                double(static_cast<int>(model)),
                spacing,
                double(normal[0]),
                double(normal[1]),
                double(normal[2])};
  {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(key);
    if (it != cache.end()) return it->second;
  }
  // Solved without the lock, so that the H_S table's nodes (h_s_table.cpp) solve their cells
  // on several threads; two threads asking for one key compute the same value.
  const bool axis = normal == std::array<int, 3>{0, 0, 0};
  const double H = axis ? energy_consistent_H_S(m, model, spacing)
                        : energy_consistent_H_S_oriented(m, model, spacing, normal);
  std::lock_guard<std::mutex> lock(mutex);
  cache.emplace(key, H);
  return H;
}

OrientedH_S cached_oriented_H_S(const Material& m, Model model, double spacing) {
  using Key = std::array<double, 6>;
  static std::mutex mutex;
  static std::map<Key, OrientedH_S> cache;
  const Key key{m.E,    m.nu, *m.strength, *m.fracture_energy, double(static_cast<int>(model)),
                spacing};
  {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(key);
    if (it != cache.end()) return it->second;
  }
  OrientedH_S r;
  r.dim = dimension(model);
  r.axis = cached_energy_H_S(m, model, spacing);  // no axis value: refused, as with "energy"
  // An orientation without its own value takes the axis one, as "energy" gives it, and is
  // named (docs/theory.md §5): refusing would turn the default against coarse lattices that
  // "energy" accepts (3D below l_ch / Dp of about 3).
  auto oriented = [&](const std::array<int, 3>& normal, const char* name) {
    try {
      return cached_energy_H_S(m, model, spacing, normal);
    } catch (const Interrupted&) {
      throw;
    } catch (const Error& e) {
      const std::string what = e.what();
      const char* why = what.find("too small for the lattice spacing") != std::string::npos
                            ? "even a brittle drop dissipates more than G_f there"
                            : "its band cell's root did not converge";
      r.fallback += std::string(r.fallback.empty() ? "" : "; ") + name + ": " + why;
      return r.axis;
    }
  };
  r.diagonal = oriented(lattice_diagonal(model), r.dim == 2 ? "the diagonal" : "(111)");
  if (r.dim == 3) r.face = oriented({1, 1, 0}, "(110)");
  std::lock_guard<std::mutex> lock(mutex);
  cache.emplace(key, r);
  return r;
}

}  // namespace lpm
