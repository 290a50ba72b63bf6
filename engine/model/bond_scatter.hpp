// Bond-order passes that add each bond's term straight into its two ends' sums
// (docs/theory.md §3): dl = B u together with S = C dl, and F = B^T f with the bond force f
// of Eq. 3 formed on the way. Each is one pass over the bonds instead of a bond pass that
// writes a bond vector and a pass over C's rows that gathers it back, so neither C's
// pattern nor f is read in the step's force phase.
//
// The bonds are split into contiguous chunks, one per thread. A particle whose bonds all lie
// in one chunk belongs to that chunk, which adds its terms in increasing bond order (the
// order of C's sorted row) from zero: the particle's sum is then the row product's
// (multiply_pattern, multiply_Bt) bit for bit, whatever the chunks. The other particles
// (seams: bonds in two chunks, about one lattice layer per chunk boundary) are summed
// afterwards along their rows of C, as the row products do.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "engine/model/bond_law.hpp"
#include "engine/model/operators.hpp"

namespace lpm {

// Eq. 3's bond force (engine/model/bond_law.hpp), the fused passes' name for it.
inline double bond_force(double a, double k, double dl, double t, double si, double sj) {
  return Eq3::force(a, k, dl, t, si, sj);
}

class BondScatter {
 public:
  BondScatter() = default;  // not usable()
  // The plan for `chunks` chunks (at least 1). Not usable() when ops lacks what
  // the passes rely on: the direction codes (has_directions), and C's rows sorted by bond,
  // each entry one of the bond's two ends in C^T, with its code (C's entry codes).
  BondScatter(const Operators& ops, int chunks);

  bool usable() const { return chunks_ > 0; }
  int chunks() const { return chunks_; }
  Index seams() const { return static_cast<Index>(seam_.size()); }

  // dl = B u and S = C dl (C's values are taken as ones: the caller checks unit_values).
  void elongations_and_sums(const Vec& u, Vec& dl, Vec& S) const;
  // F = B^T f with f_b = bond_force(a, k_b, dl_b, t, s_i, s_j) when s is given, and
  // f_b = -a (k_b dl_b) when not (T = 0).
  void forces(const Vec& k, double a, const Vec& dl, const Vec* s, double t, Vec& F) const;

 private:
  const Operators* ops_ = nullptr;
  int chunks_ = 0;
  std::vector<Index> first_;          // chunk c's bonds: [first_[c], first_[c + 1])
  std::vector<std::uint8_t> is_seam_;  // per particle: 1 when its bonds span two chunks
  std::vector<Index> seam_;             // those particles
  template <int Dim>
  void elongations_and_sums_(const Vec& u, Vec& dl, Vec& S) const;
  template <int Dim>
  void forces_(const Vec& k, double a, const Vec& dl, const Vec* s, double t, Vec& F) const;
};

}  // namespace lpm
