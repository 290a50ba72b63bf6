// How a body is split over the processes of a distributed run (docs/ARCHITECTURE.md,
// "Distributed runs"). Under lpm run each process builds its band of grid layers alone
// (Lattice::band; band_layers); a whole body can also be split (plan_part). Either way each
// process owns a contiguous range of the body's particle indices:
// a range is a slab across the lattice's slowest axis (y in 2D, z in 3D by default; any axis
// with Lattice's `slowest`, lpm.body{slowest_axis = ...}). Contiguous ranges keep each process's
// rows of B, C and P in the serial order of their entries (so the products are the serial ones, bit
// for bit) and make the owned particles one contiguous block of every field in the run file. Its
// ghosts are the particles its bonds reach on other processes: one layer, since S = C dl and D are
// exchanged rather than recomputed (halo.hpp).
#pragma once
#include <utility>
#include <vector>

#include "engine/model/body.hpp"

namespace lpm {

// ranks + 1 boundaries: process r owns particles [bounds[r], bounds[r + 1]) of `particles`,
// as equal as whole particles allow.
std::vector<Index> slab_bounds(Index particles, int ranks);

struct PartPlan {
  int rank = 0;
  std::vector<Index> bounds;      // slab_bounds of the whole body
  std::vector<Index> particles;   // sorted global indices: the owned range and the ghosts
  Index owned_begin = 0, owned_end = 0;  // global owned range
  std::vector<int> ghost_owner;   // per particle of `particles`, its owner (rank for owned)
};

PartPlan plan_part(const Lattice& whole, int rank, int ranks);
// The same with given boundaries (ranks + 1, increasing, from 0 to the whole's count).
PartPlan plan_part(const Lattice& whole, int rank, std::vector<Index> bounds);

// The layers [first, second) of `layers` along the slowest axis that process `rank` of
// `ranks` builds as its band: as equal as whole layers allow (particles removed later may
// leave the bands unequal).
std::pair<Index, Index> band_layers(Index layers, int rank, int ranks);

// The plan of a band's part (Lattice::band), given every process's count of owned particles
// in rank order (its band's owned_end() - owned_begin(), after every removal): the owned
// range follows the lower bands' particles, and the ghosts are the far ends of the owned
// particles' bonds. Every process must own at least one particle.
PartPlan plan_band(const Lattice& band, int rank, const std::vector<Index>& owned_counts);

// The body restricted to a plan: Lattice::part, the same material, model and thickness, and
// every boundary condition and no-damage zone on the owned members of its set. `body` is
// the whole body (plan_part) or this process's band (plan_band).
Body part_of(const Body& body, const PartPlan& plan);

}  // namespace lpm
