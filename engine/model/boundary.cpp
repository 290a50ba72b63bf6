#include "engine/model/boundary.hpp"

namespace lpm {

TimeFunction ramp(double v0, double t0) {
  LPM_REQUIRE(t0 > 0, "ramp time t0 = ", t0, " must be > 0");
  return TimeFunction([v0, t0](double t) { return t < t0 ? v0 * t / t0 : v0; });  // Eq. 19
}

int axis_from_string(const std::string& axis, int dim) {
  const int a = axis == "x" ? 0 : axis == "y" ? 1 : axis == "z" ? 2 : -1;
  LPM_REQUIRE(a >= 0 && a < dim, "axis '", axis, "' ", a < 0 ? "is not an axis" : "does not exist",
              " in a ", dim, "D body (", dim == 2 ? "x or y" : "x, y or z", ")");
  return a;
}

namespace {
bool empty_everywhere(const DofGroup& g, const Halo* halo) {
  const double n = static_cast<double>(g.dofs.size());
  return (halo ? halo->sum(n) : n) == 0;
}
}  // namespace

std::vector<DofGroup> velocity_dof_groups(const Lattice& lattice,
                                          const std::vector<VelocityBC>& bcs, int dim,
                                          const Halo* halo) {
  std::vector<int> owner(static_cast<std::size_t>(lattice.count() * dim), -1);
  for (int g = 0; g < static_cast<int>(bcs.size()); ++g)
    for (Index p : lattice.set(bcs[g].set)) owner[p * dim + bcs[g].axis] = g;
  std::vector<DofGroup> groups;
  for (int g = 0; g < static_cast<int>(bcs.size()); ++g) {
    DofGroup grp;
    grp.value = bcs[g].velocity;
    grp.bc = g;
    for (Index p : lattice.set(bcs[g].set))
      if (owner[p * dim + bcs[g].axis] == g) grp.dofs.push_back(p * dim + bcs[g].axis);
    if (empty_everywhere(grp, halo)) continue;
    grp.does_work = !grp.value.is_zero();
    grp.u_before.resize(grp.dofs.size());
    grp.v_free.resize(grp.dofs.size());
    grp.current = grp.value(0.0);
    groups.push_back(std::move(grp));
  }
  return groups;
}

std::vector<DofGroup> traction_dof_groups(const Lattice& lattice,
                                          const std::vector<TractionBC>& bcs, int dim,
                                          const Halo* halo) {
  std::vector<DofGroup> groups;
  for (const auto& t : bcs) {
    DofGroup grp;
    grp.value = t.traction;
    for (Index p : lattice.set(t.set)) grp.dofs.push_back(p * dim + t.axis);
    if (empty_everywhere(grp, halo)) continue;
    grp.does_work = !grp.value.is_zero();
    grp.u_before.resize(grp.dofs.size());
    groups.push_back(std::move(grp));
  }
  return groups;
}

}  // namespace lpm
