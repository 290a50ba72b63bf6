#include "engine/model/bond_scatter.hpp"

#include <algorithm>

#include "engine/core/parallel.hpp"
#include "engine/core/prefetch.hpp"
#include "engine/model/directional.hpp"

namespace lpm {

namespace {
// Zero out[0, n), then every chunk's bonds through bonds(first, last), then every seam
// through seam(I), each phase after the previous one has ended on every thread. A bond of
// chunk c adds only to its ends that are not seams: all their bonds lie in c, so no other
// thread touches their sums; the seams' sums, which two chunks share, are left to seam().
template <class Bonds, class Seam>
void run(int chunks, const Index* first, double* out, Index n, const std::vector<Index>& seams, Bonds&& bonds,
         Seam&& seam) {
  const Index ns = static_cast<Index>(seams.size());
  const Index* seam_at = seams.data();
  // A serial run stays out of OpenMP (parallel.hpp: a one-thread region allocates).
  if (threads() == 1 || chunks == 1) {
    std::fill(out, out + n, 0.0);
    for (int c = 0; c < chunks; ++c) bonds(first[c], first[c + 1]);
    for (Index s = 0; s < ns; ++s) seam(seam_at[s]);
    return;
  }
#pragma omp parallel
  {
#pragma omp for schedule(static)
    for (Index i = 0; i < n; ++i) out[i] = 0.0;
#pragma omp for schedule(static)
    for (int c = 0; c < chunks; ++c) bonds(first[c], first[c + 1]);
#pragma omp for schedule(static)
    for (Index s = 0; s < ns; ++s) seam(seam_at[s]);
  }
}
}  // namespace

BondScatter::BondScatter(const Operators& ops, int chunks) {
  if (!has_directions(ops) || ops.C.rows() != ops.particles || ops.C.cols() != ops.bonds) return;
  const Index N = ops.particles, nb = ops.bonds;
  const int* outer = ops.C.outerIndexPtr();
  const int* bond = ops.C.innerIndexPtr();
  const int* ends = ops.Ct.innerIndexPtr();
  const std::uint8_t* code = ops.entry_code.data();
  if (ops.C.nonZeros() != 2 * nb) return;
  // Every entry (I, b) of C is one of b's two distinct ends with b's code (+ at the first
  // end, - at the second), and rows are sorted: with 2 entries per bond, each bond then sits
  // in exactly the rows of its two ends, where the passes add it.
  for (Index I = 0; I < N; ++I)
    for (int e = outer[I]; e < outer[I + 1]; ++e) {
      const Index b = bond[e];
      if (b < 0 || b >= nb || (e > outer[I] && bond[e - 1] >= b) || ends[2 * b] == ends[2 * b + 1]) return;
      const std::uint8_t expected = ops.bond_code[b];
      if (ends[2 * b] == I) {
        if (code[e] != expected) return;
      } else if (ends[2 * b + 1] == I) {
        if (code[e] != (expected ^ Operators::kNegative)) return;
      } else {
        return;
      }
    }
  chunks_ = std::max(chunks, 1);
  first_.resize(chunks_ + 1);
  for (int c = 0; c <= chunks_; ++c) first_[c] = nb * c / chunks_;
  const auto chunk_of = [&](Index b) {
    return static_cast<int>(std::upper_bound(first_.begin(), first_.end(), b) - first_.begin()) - 1;
  };
  is_seam_.assign(N, 0);
  for (Index I = 0; I < N; ++I)
    if (outer[I] < outer[I + 1] && chunk_of(bond[outer[I]]) != chunk_of(bond[outer[I + 1] - 1])) {
      is_seam_[I] = 1;
      seam_.push_back(I);
    }
  ops_ = &ops;
}

void BondScatter::elongations_and_sums(const Vec& u, Vec& dl, Vec& S) const {
  LPM_ASSERT(usable() && u.size() == ops_->dofs && dl.size() == ops_->bonds && S.size() == ops_->particles);
  if (ops_->dim == 2)
    elongations_and_sums_<2>(u, dl, S);
  else
    elongations_and_sums_<3>(u, dl, S);
}

void BondScatter::forces(const Vec& k, double a, const Vec& dl, const Vec* s, double t, Vec& F) const {
  LPM_ASSERT(usable() && k.size() == ops_->bonds && dl.size() == ops_->bonds && F.size() == ops_->dofs);
  LPM_ASSERT(!s || s->size() == ops_->particles);
  if (ops_->dim == 2)
    forces_<2>(k, a, dl, s, t, F);
  else
    forces_<3>(k, a, dl, s, t, F);
}

template <int Dim>
void BondScatter::elongations_and_sums_(const Vec& u, Vec& dl, Vec& S) const {
  const DirectionTable table(*ops_);
  const int* ends = ops_->Ct.innerIndexPtr();
  const std::uint8_t* code = ops_->bond_code.data();
  const int* outer = ops_->C.outerIndexPtr();
  const int* bond = ops_->C.innerIndexPtr();
  const std::uint8_t* seam = is_seam_.data();
  const double* x = u.data();
  double* out = dl.data();
  double* sum = S.data();
  run(
      chunks_, first_.data(), sum, ops_->particles, seam_,
      [&, ends, code, seam, x, out, sum](Index first, Index last) {
        for (Index b = first; b < last; ++b) {
          if (prefetch_point(b, last)) {
            const Index ahead = b + kPrefetchBonds;
            prefetch_ends(ends, ahead);
            prefetch_write(out + ahead);
          }
          const Index i = ends[2 * b], j = ends[2 * b + 1];
          const double d = bond_elongation<Dim>(table.w[code[b]], x + i * Dim, x + j * Dim);
          out[b] = d;
          if (!seam[i]) sum[i] += d;
          if (!seam[j]) sum[j] += d;
        }
      },
      [outer, bond, out, sum](Index I) {  // multiply_pattern's row I
        double s = 0.0;
        for (int e = outer[I]; e < outer[I + 1]; ++e) s += out[bond[e]];
        sum[I] = s;
      });
}

template <int Dim>
void BondScatter::forces_(const Vec& k, double a, const Vec& dl, const Vec* s, double t, Vec& F) const {
  const DirectionTable table(*ops_);
  const int* ends = ops_->Ct.innerIndexPtr();
  const std::uint8_t* code = ops_->bond_code.data();
  const std::uint8_t* entry = ops_->entry_code.data();
  const int* outer = ops_->C.outerIndexPtr();
  const int* bond = ops_->C.innerIndexPtr();
  const std::uint8_t* seam = is_seam_.data();
  const double* kb = k.data();
  const double* d = dl.data();
  const double* sp = s ? s->data() : nullptr;
  double* out = F.data();
  const auto force = [ends, kb, d, sp, a, t](Index b) {
    return sp ? bond_force(a, kb[b], d[b], t, sp[ends[2 * b]], sp[ends[2 * b + 1]])
              : Eq3::local_force(a, kb[b], d[b]);
  };
  run(
      chunks_, first_.data(), out, ops_->dofs, seam_,
      [&, ends, code, seam, out](Index first, Index last) {
        // Each end's sum goes through memory, not registers: successive particles'
        // store-and-reload chains overlap, and the other ends' gathers bound the pass
        // (docs/performance.md, "Designs measured and not kept").
        for (Index b = first; b < last; ++b) {
          const Index i = ends[2 * b], j = ends[2 * b + 1];
          const double f = force(b);
          if (!seam[i]) {
            const double* w = table.w[code[b]];
            for (int q = 0; q < Dim; ++q) out[i * Dim + q] += w[q] * f;
          }
          if (!seam[j]) {
            const double* w = table.w[code[b] ^ Operators::kNegative];
            for (int q = 0; q < Dim; ++q) out[j * Dim + q] += w[q] * f;
          }
        }
      },
      [&, outer, bond, entry, out](Index I) {  // multiply_Bt's row I
        double sum[Dim] = {};
        for (int e = outer[I]; e < outer[I + 1]; ++e) {
          const double* w = table.w[entry[e]];
          const double f = force(bond[e]);
          for (int q = 0; q < Dim; ++q) sum[q] += w[q] * f;
        }
        for (int q = 0; q < Dim; ++q) out[I * Dim + q] = sum[q];
      });
}

}  // namespace lpm
