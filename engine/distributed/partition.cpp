#include "engine/distributed/partition.hpp"

#include <algorithm>

namespace lpm {

std::vector<Index> slab_bounds(Index particles, int ranks) {
  LPM_REQUIRE(ranks >= 1, "a run needs at least one process, got ", ranks);
  LPM_REQUIRE(particles >= ranks, "a body of ", particles, " particles cannot be split over ", ranks,
              " processes");
  std::vector<Index> bounds(ranks + 1);
  for (int r = 0; r <= ranks; ++r) bounds[r] = particles * r / ranks;
  return bounds;
}

PartPlan plan_part(const Lattice& whole, int rank, int ranks) {
  PartPlan plan;
  plan.rank = rank;
  plan.bounds = slab_bounds(whole.count(), ranks);
  LPM_REQUIRE(rank >= 0 && rank < ranks, "rank ", rank, " out of range [0, ", ranks, ")");
  plan.owned_begin = plan.bounds[rank];
  plan.owned_end = plan.bounds[rank + 1];
  const auto owned = [&](Index p) { return p >= plan.owned_begin && p < plan.owned_end; };
  std::vector<Index> ghosts;
  for (const auto& b : whole.bonds()) {
    if (owned(b.i) && !owned(b.j)) ghosts.push_back(b.j);
    if (owned(b.j) && !owned(b.i)) ghosts.push_back(b.i);
  }
  std::sort(ghosts.begin(), ghosts.end());
  ghosts.erase(std::unique(ghosts.begin(), ghosts.end()), ghosts.end());
  plan.particles.reserve(ghosts.size() + (plan.owned_end - plan.owned_begin));
  auto g = ghosts.begin();
  for (; g != ghosts.end() && *g < plan.owned_begin; ++g) plan.particles.push_back(*g);
  for (Index p = plan.owned_begin; p < plan.owned_end; ++p) plan.particles.push_back(p);
  for (; g != ghosts.end(); ++g) plan.particles.push_back(*g);
  plan.ghost_owner.resize(plan.particles.size());
  for (std::size_t q = 0; q < plan.particles.size(); ++q) {
    const Index p = plan.particles[q];
    plan.ghost_owner[q] =
        static_cast<int>(std::upper_bound(plan.bounds.begin(), plan.bounds.end(), p) - plan.bounds.begin()) - 1;
  }
  return plan;
}

Body part_of(const Body& whole, const PartPlan& plan) {
  Body part(whole.lattice().part(plan.particles, plan.owned_begin, plan.owned_end), whole.material(),
            whole.model(), whole.thickness());
  for (const auto& bc : whole.velocity_bcs()) part.velocity_bc(bc.set, bc.axis, bc.velocity);
  for (const auto& bc : whole.traction_bcs()) part.traction_bc(bc.set, bc.axis, bc.traction);
  for (SetId s : whole.no_damage_sets()) part.no_damage(s);
  return part;
}

}  // namespace lpm
