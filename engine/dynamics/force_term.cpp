#include "engine/dynamics/force_term.hpp"

namespace lpm {

void Tractions::add(const Vec&, double, Vec& F) {
  for (const auto& g : groups_) {
    const double f = g.current * area_;
    for (Index d : g.dofs) F[d] += f;
  }
}

}  // namespace lpm
