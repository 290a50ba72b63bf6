// The particles of a body: a 2D square or 3D simple-cubic lattice of spacing Dp filling a
// box, minus removed particles; its bonds to first and second neighbours, minus cut bonds;
// and the particle sets that boundary conditions and diagnostics refer to.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "engine/core/types.hpp"

namespace lpm {

struct Bond {
  int i = 0, j = 0;       // particles, i < j
  std::uint8_t kind = 0;  // 0: first neighbour, 1: second neighbour
  // Which of the lattice's bond directions (up to sign) it lies along: an index into
  // lattice_directions(dim), 4 in 2D, 9 in 3D.
  std::uint8_t direction = 0;
};

// The bond directions of the square (2D) and simple-cubic (3D) lattice, one per pair +-d,
// as integer grid offsets: 2D (1,0), (0,1), (1,1), (1,-1); 3D the three axes, then the six
// face diagonals. Bond::direction indexes this list.
struct LatticeDirection {
  int d[3];
  std::uint8_t kind;  // 0 for an axis (first neighbour), 1 for a diagonal (second)
};
const std::vector<LatticeDirection>& lattice_directions(int dim);

// A set of particles by index; kept valid by the Lattice when particles are removed.
using SetId = int;

class Lattice {
 public:
  // box = {xmin, ymin, xmax, ymax} (dim 2) or {xmin, ymin, zmin, xmax, ymax, zmax} (dim 3).
  // Particles sit at cell centres: n = round((max - min)/Dp) cells along each axis.
  // Particles are numbered along the axes in order, the last (y in 2D, z in 3D) slowest;
  // slowest = 0, 1 or 2 numbers that axis slowest instead, the others in order (a
  // distributed run cuts its slabs along the slowest axis: the longest one of a plate).
  Lattice(int dim, double spacing, const std::vector<double>& box, int slowest = -1);
  // Cells along each axis of that lattice: n = round((max - min)/Dp) (checked as above).
  static std::array<Index, 3> cells(int dim, double spacing, const std::vector<double>& box);
  // Layers along the slowest axis (-1: the last).
  static Index layers(int dim, double spacing, const std::vector<double>& box, int slowest = -1);
  // A band of that lattice for one process of a distributed run, built without the rest
  // (docs/ARCHITECTURE.md, "Distributed runs"): the grid layers [layer_begin, layer_end)
  // along the slowest axis owned, and one layer on each side as ghosts,
  // with the bonds among them. Particles are numbered as in the whole lattice, in the same
  // order, so a band-local index q is the whole body's offset + (q - owned_begin()), where
  // offset counts the particles the lower bands own. Particles can be removed and bonds cut
  // as in the whole lattice (predicates see the band only); sets hold owned particles only.
  static Lattice band(int dim, double spacing, const std::vector<double>& box, Index layer_begin,
                      Index layer_end, int slowest = -1);
  int slowest_axis() const { return order_[dim_ - 1]; }

  int dim() const { return dim_; }
  double spacing() const { return spacing_; }
  Index count() const { return static_cast<Index>(grid_index_.size()); }
  const std::vector<double>& box() const { return box_; }
  // Particle-major reference positions: x1, y1[, z1], x2, ...
  const Vec& reference_position() const { return X_; }
  const std::vector<Bond>& bonds() const { return bonds_; }
  // A band's or part's bond belongs to the process owning its first end, so that every bond
  // of the body is counted once over the processes; a whole lattice owns all of them.
  bool owned_bond(const Bond& b) const { return b.i >= owned_begin() && b.i < owned_end(); }
  Index owned_bond_count() const;
  // Number of neighbours of a particle with a full bond set: 8 in 2D, 18 in 3D.
  int full_bond_count() const { return dim_ == 2 ? 8 : 18; }
  // Bonds per particle as built (after removals and cuts): the boundary correction of Eq. 18.
  std::vector<int> bond_counts() const;

  // Removes every particle for which pred(x) is true, with its bonds; sets are remapped.
  // Returns the number removed among the owned particles (all of a whole lattice; a band's
  // owned ones, so that the sum over the bands is the body's).
  Index remove_particles(const std::function<bool(const double* x)>& pred);
  // Remove-bond notch: cuts every bond whose segment crosses the segment a-b (2D) ...
  // Both return the number of owned bonds cut (owned_bond: all of a whole lattice).
  Index cut_bonds(const std::array<double, 2>& a, const std::array<double, 2>& b);
  // ... or the planar rectangle with corner p0 and edges p1 - p0, p2 - p0 (3D).
  Index cut_bonds(const std::array<double, 3>& p0, const std::array<double, 3>& p1,
                  const std::array<double, 3>& p2);

  SetId add_set(std::vector<Index> particles);
  // The particles for which pred(x) is true; on a part() only the owned ones, so that a
  // set's sums (reactions, trackers, boundary dofs) count each particle on one process.
  SetId add_set(const std::function<bool(const double* x)>& pred);
  const std::vector<Index>& set(SetId id) const;
  int set_count() const { return static_cast<int>(sets_.size()); }

  // The part of this lattice one process of a distributed run holds (docs/ARCHITECTURE.md,
  // "Distributed runs"): the given particles (sorted, global indices; the contiguous range
  // [owned_begin, owned_end) among them, the rest its ghosts), renumbered in the same order,
  // so every row of an operator keeps the serial order of its entries. It has the bonds
  // with at least one owned end, in their order here, and every set restricted to its owned
  // members. A part cannot have particles removed or bonds cut: edit the whole lattice.
  // From a band, `particles` and the owned range are the band's local indices.
  Lattice part(const std::vector<Index>& particles, Index owned_begin, Index owned_end) const;
  bool is_part() const { return kind_ == Kind::Part; }
  bool is_band() const { return kind_ == Kind::Band; }
  // Local indices [owned_begin, owned_end) of a band's or part's owned particles (all for a
  // whole lattice).
  Index owned_begin() const { return kind_ == Kind::Whole ? 0 : owned_begin_; }
  Index owned_end() const { return kind_ == Kind::Whole ? count() : owned_end_; }

 private:
  enum class Kind { Whole, Band, Part };
  Lattice(int dim, double spacing, const std::vector<double>& box, Index layer_begin,
          Index layer_end, int slowest);
  void build_bonds(Index first_cell, Index layer_begin, Index layer_end);
  Index remove_bonds_where(const std::function<bool(const Bond&)>& cut);

  int dim_;
  double spacing_;
  std::vector<double> box_;
  std::array<Index, 3> cells_{1, 1, 1};
  std::array<int, 3> order_{0, 1, 2};  // the axes from the fastest to the slowest
  std::vector<Index> grid_index_;  // grid cell of each particle
  Vec X_;
  std::vector<Bond> bonds_;
  std::vector<std::vector<Index>> sets_;
  Kind kind_ = Kind::Whole;
  Index owned_begin_ = 0, owned_end_ = 0;  // a band's or part's owned local range
};

}  // namespace lpm
