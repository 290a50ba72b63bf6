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
  return plan_part(whole, rank, slab_bounds(whole.count(), ranks));
}

PartPlan plan_part(const Lattice& whole, int rank, std::vector<Index> bounds) {
  const int ranks = static_cast<int>(bounds.size()) - 1;
  LPM_REQUIRE(ranks >= 1 && bounds.front() == 0 && bounds.back() == whole.count() &&
                  std::is_sorted(bounds.begin(), bounds.end()),
              "slab boundaries must rise from 0 to the body's ", whole.count(), " particles");
  PartPlan plan;
  plan.rank = rank;
  plan.bounds = std::move(bounds);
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

std::pair<Index, Index> band_layers(Index layers, int rank, int ranks) {
  LPM_REQUIRE(ranks >= 1 && rank >= 0 && rank < ranks, "rank ", rank, " out of range [0, ", ranks,
              ")");
  LPM_REQUIRE(
      layers >= ranks, "the body has ", layers,
      " layers of particles along its slowest axis, fewer than the ", ranks,
      " processes: each process needs at least one (use fewer processes, or number a longer axis "
      "slowest: lpm.body{slowest_axis = ...})");
  return {layers * rank / ranks, layers * (rank + 1) / ranks};
}

PartPlan plan_band(const Lattice& band, int rank, const std::vector<Index>& owned_counts) {
  LPM_REQUIRE(band.is_band(), "plan_band needs a band of a lattice (Lattice::band)");
  const int ranks = static_cast<int>(owned_counts.size());
  LPM_REQUIRE(rank >= 0 && rank < ranks, "rank ", rank, " out of range [0, ", ranks, ")");
  LPM_REQUIRE(owned_counts[rank] == band.owned_end() - band.owned_begin(), "process ", rank,
              " owns ", band.owned_end() - band.owned_begin(), " particles, not ",
              owned_counts[rank]);
  PartPlan plan;
  plan.rank = rank;
  plan.bounds.assign(ranks + 1, 0);
  for (int r = 0; r < ranks; ++r) {
    LPM_REQUIRE(owned_counts[r] >= 1, "process ", r, " of ", ranks,
                " owns no particle: every particle of its ",
                "layers was removed (use fewer processes)");
    plan.bounds[r + 1] = plan.bounds[r] + owned_counts[r];
  }
  plan.owned_begin = plan.bounds[rank];
  plan.owned_end = plan.bounds[rank + 1];
  // Band-local q is global offset + (q - owned_begin()): the lower ghosts are the top layer
  // of the band below, the upper ones the bottom layer of the band above.
  const Index shift = plan.owned_begin - band.owned_begin();
  const auto owned = [&](Index q) { return q >= band.owned_begin() && q < band.owned_end(); };
  std::vector<char> reached(band.count(), 0);
  for (Index q = band.owned_begin(); q < band.owned_end(); ++q) reached[q] = 1;
  for (const auto& b : band.bonds()) {
    if (owned(b.i) || owned(b.j)) reached[b.i] = reached[b.j] = 1;
  }
  for (Index q = 0; q < band.count(); ++q)
    if (reached[q]) plan.particles.push_back(q + shift);
  plan.ghost_owner.resize(plan.particles.size());
  for (std::size_t k = 0; k < plan.particles.size(); ++k) {
    const Index p = plan.particles[k];
    LPM_REQUIRE(p >= 0 && p < plan.bounds.back(), "the processes built different bodies: particle ",
                p, " of this band lies outside the body's ", plan.bounds.back(),
                " (a predicate given to ",
                "remove_particles must be a function of the position alone)");
    plan.ghost_owner[k] =
        static_cast<int>(std::upper_bound(plan.bounds.begin(), plan.bounds.end(), p) -
                         plan.bounds.begin()) -
        1;
  }
  return plan;
}

Body part_of(const Body& body, const PartPlan& plan) {
  // A band numbers its particles from its lowest ghost: plan's indices less this shift.
  const Lattice& lattice = body.lattice();
  const Index shift = lattice.is_band() ? plan.owned_begin - lattice.owned_begin() : 0;
  std::vector<Index> local = plan.particles;
  for (Index& p : local) p -= shift;
  Body part(lattice.part(local, plan.owned_begin - shift, plan.owned_end - shift), body.material(),
            body.model(), body.thickness());
  for (const auto& bc : body.velocity_bcs()) part.velocity_bc(bc.set, bc.axis, bc.velocity);
  for (const auto& bc : body.traction_bcs()) part.traction_bc(bc.set, bc.axis, bc.traction);
  for (SetId s : body.no_damage_sets()) part.no_damage(s);
  return part;
}

}  // namespace lpm
