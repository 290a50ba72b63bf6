#include "engine/model/directional.hpp"

#include "engine/core/parallel.hpp"
#include "engine/core/prefetch.hpp"
#include "engine/core/spmv.hpp"

namespace lpm {

namespace {
// Below this many rows a product stays serial (as spmv.cpp): a parallel region costs more.
constexpr long kParallelRows = 4096;

template <class Row>
void rows(long n, Row&& row) {
  if (threads() == 1 || n < kParallelRows) {
    for (long r = 0; r < n; ++r) row(r);
    return;
  }
#pragma omp parallel for schedule(static)
  for (long r = 0; r < n; ++r) row(r);
}

template <int Dim>
void elongations(const Operators& ops, const Vec& u, Vec& dl, Index first, Index last) {
  const DirectionTable table(ops);
  const int* ends = ops.Ct.innerIndexPtr();
  const std::uint8_t* code = ops.bond_code.data();
  const double* x = u.data();
  double* out = dl.data();
  rows(static_cast<long>(last - first), [&, ends, code, x, out, first, last](long r) {
    const long b = first + r;
    if (prefetch_point(b, last)) {  // the bond streams ahead (prefetch.hpp)
      const Index ahead = b + kPrefetchBonds;
      prefetch_ends(ends, ahead);
      prefetch_write(out + ahead);
    }
    out[b] = bond_elongation<Dim>(table.w[code[b]], x + static_cast<Index>(ends[2 * b]) * Dim,
                                  x + static_cast<Index>(ends[2 * b + 1]) * Dim);
  });
}

template <int Dim>
void forces(const Operators& ops, const Vec& f, Vec& F) {
  const DirectionTable table(ops);
  const int* outer = ops.C.outerIndexPtr();
  const int* bond = ops.C.innerIndexPtr();
  const std::uint8_t* code = ops.entry_code.data();
  const double* in = f.data();
  double* out = F.data();
  // Particles I and I + 1 together: 2 Dim independent sums in flight instead of Dim, each
  // particle's in its own order (the same bits as one at a time).
  const long n = static_cast<long>(ops.particles);
  rows((n + 1) / 2, [&, n, outer, bond, code, in, out](long half) {
    const long I = 2 * half;
    double s[Dim] = {}, t[Dim] = {};
    int e = outer[I];
    const int end = outer[I + 1];
    if (I + 1 < n) {
      int g = outer[I + 1];
      const int end_g = outer[I + 2];
      for (; e < end && g < end_g; ++e, ++g) {
        const double* w = table.w[code[e]];
        const double* v = table.w[code[g]];
        const double fe = in[bond[e]], fg = in[bond[g]];
        for (int a = 0; a < Dim; ++a) {
          s[a] += w[a] * fe;
          t[a] += v[a] * fg;
        }
      }
      for (; g < end_g; ++g) {
        const double* v = table.w[code[g]];
        const double fg = in[bond[g]];
        for (int a = 0; a < Dim; ++a) t[a] += v[a] * fg;
      }
      for (int a = 0; a < Dim; ++a) out[(I + 1) * Dim + a] = t[a];
    }
    for (; e < end; ++e) {
      const double* w = table.w[code[e]];
      const double fe = in[bond[e]];
      for (int a = 0; a < Dim; ++a) s[a] += w[a] * fe;
    }
    for (int a = 0; a < Dim; ++a) out[I * Dim + a] = s[a];
  });
}
}  // namespace

bool has_directions(const Operators& ops) {
  return static_cast<Index>(ops.bond_code.size()) == ops.bonds &&
         static_cast<Index>(ops.entry_code.size()) == ops.C.nonZeros() && ops.C.isCompressed() &&
         two_per_row(ops.Ct) && !ops.half_normal.empty();
}

void multiply_B(const Operators& ops, const Vec& u, Vec& dl) { multiply_B(ops, u, dl, 0, ops.bonds); }

void multiply_B(const Operators& ops, const Vec& u, Vec& dl, Index first, Index last) {
  LPM_ASSERT(u.size() == ops.dofs && dl.size() == ops.bonds && u.data() != dl.data());
  LPM_ASSERT(0 <= first && first <= last && last <= ops.bonds);
  if (ops.dim == 2)
    elongations<2>(ops, u, dl, first, last);
  else
    elongations<3>(ops, u, dl, first, last);
}

void multiply_B_runs(const Operators& ops, const Vec& u, Vec& dl,
                     const std::vector<IndexRun>& runs) {
  LPM_ASSERT(u.size() == ops.dofs && dl.size() == ops.bonds && u.data() != dl.data());
  const DirectionTable table(ops);
  const int* ends = ops.Ct.innerIndexPtr();
  const std::uint8_t* code = ops.bond_code.data();
  const double* x = u.data();
  double* out = dl.data();
  auto each = [&](auto dim) {
    constexpr int Dim = decltype(dim)::value;
    for_runs(runs, [&, ends, code, x, out](Index first, Index last) {
      for (Index b = first; b < last; ++b)
        out[b] = bond_elongation<Dim>(table.w[code[b]], x + static_cast<Index>(ends[2 * b]) * Dim,
                                      x + static_cast<Index>(ends[2 * b + 1]) * Dim);
    });
  };
  if (ops.dim == 2)
    each(std::integral_constant<int, 2>{});
  else
    each(std::integral_constant<int, 3>{});
}

void multiply_Bt(const Operators& ops, const Vec& f, Vec& F) {
  LPM_ASSERT(f.size() == ops.bonds && F.size() == ops.dofs && f.data() != F.data());
  if (ops.dim == 2)
    forces<2>(ops, f, F);
  else
    forces<3>(ops, f, F);
}

}  // namespace lpm
