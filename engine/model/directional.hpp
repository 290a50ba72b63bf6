// The step's products with B and B^T in factored form (Operators::bond_code, entry_code,
// half_normal; docs/theory.md §3): the lattice's bonds lie along 4 (2D) or 9 (3D)
// directions, so a bond needs its two ends (C^T's row) and one byte, not the 2 to 6 values
// and column indices of its CSR row. Each product sums the same terms in the same order as
// multiply() on the CSR matrix (the exact zeros of axis-aligned bonds add +-0, which leaves
// a sum unchanged), so the results are those of the CSR product bit for bit, for finite
// inputs (0 x inf is NaN where the CSR product, which leaves the zero out, has none).
#pragma once
#include <vector>

#include "engine/core/parallel.hpp"
#include "engine/model/operators.hpp"

namespace lpm {

// The signed coefficients of every code: w[code] = +-1/2 n_d, padded to 4 lanes.
struct DirectionTable {
  alignas(32) double w[256][4] = {};
  explicit DirectionTable(const Operators& ops) {
    for (std::size_t d = 0; d < ops.half_normal.size(); ++d)
      for (int a = 0; a < 3; ++a) {
        w[d][a] = ops.half_normal[d][a];
        w[d | Operators::kNegative][a] = -ops.half_normal[d][a];
      }
  }
};

// dl_b = w . u_i - w . u_j in the CSR row's order (+w_a u_(i,a) for a = 0.., then
// -w_a u_(j,a)). Every caller compiles with -ffp-contract=off (CMakeLists.txt), so that
// the sum is the CSR product's bit for bit.
template <int Dim>
inline double bond_elongation(const double* w, const double* ui, const double* uj) {
  double s = 0.0;
  for (int a = 0; a < Dim; ++a) s += w[a] * ui[a];
  for (int a = 0; a < Dim; ++a) s += -w[a] * uj[a];
  return s;
}

// True when ops carries the direction codes for its bonds and C's entries, with C^T's rows
// the bonds' two ends (what assemble_operators builds; operators made otherwise use the CSR).
bool has_directions(const Operators& ops);

// dl = B u (Eq. 3): dl_b = 1/2 n_b . (u_i - u_j).
void multiply_B(const Operators& ops, const Vec& u, Vec& dl);
// The rows [first, last) of dl = B u alone (the others untouched): the bonds whose ends are
// all owned, while a distributed run's ghost displacements travel (InternalForce).
void multiply_B(const Operators& ops, const Vec& u, Vec& dl, Index first, Index last);
// dl_b = (B u)_b for the bonds of the runs alone (FarFieldSkip's), each as the products form
// it; the runs shared among the threads.
void multiply_B_runs(const Operators& ops, const Vec& u, Vec& dl,
                     const std::vector<IndexRun>& runs);
// F = B^T f: F_I = sum over I's bonds of +-1/2 n_b f_b, in the order of C's row I.
void multiply_Bt(const Operators& ops, const Vec& f, Vec& F);

}  // namespace lpm
