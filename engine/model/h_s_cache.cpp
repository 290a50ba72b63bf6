#include "engine/model/h_s_cache.hpp"

#include <map>
#include <mutex>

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
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  const bool axis = normal == std::array<int, 3>{0, 0, 0};
  const double H = axis ? energy_consistent_H_S(m, model, spacing)
                        : energy_consistent_H_S_oriented(m, model, spacing, normal);
  cache.emplace(key, H);
  return H;
}

OrientedH_S cached_oriented_H_S(const Material& m, Model model, double spacing) {
  OrientedH_S r;
  r.dim = dimension(model);
  r.axis = cached_energy_H_S(m, model, spacing);
  r.diagonal = cached_energy_H_S(m, model, spacing, lattice_diagonal(model));
  if (r.dim == 3) r.face = cached_energy_H_S(m, model, spacing, {1, 1, 0});
  return r;
}

}  // namespace lpm
