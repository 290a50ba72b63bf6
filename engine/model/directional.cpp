#include "engine/model/directional.hpp"

#include "engine/core/parallel.hpp"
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

// The signed coefficients of every code: table[code] = +-1/2 n_d, padded to 4 lanes.
struct Coefficients {
  alignas(32) double w[256][4] = {};
  explicit Coefficients(const Operators& ops) {
    for (std::size_t d = 0; d < ops.half_normal.size(); ++d)
      for (int a = 0; a < 3; ++a) {
        w[d][a] = ops.half_normal[d][a];
        w[d | Operators::kNegative][a] = -ops.half_normal[d][a];
      }
  }
};

template <int Dim>
void elongations(const Operators& ops, const Vec& u, Vec& dl) {
  const Coefficients table(ops);
  const int* ends = ops.Ct.innerIndexPtr();
  const std::uint8_t* code = ops.bond_code.data();
  const double* x = u.data();
  double* out = dl.data();
  // The CSR row's order: +w_a u_(i,a) for a = 0.., then -w_a u_(j,a).
  rows(static_cast<long>(ops.bonds), [&, ends, code, x, out](long b) {
    const double* w = table.w[code[b]];
    const double* ui = x + static_cast<Index>(ends[2 * b]) * Dim;
    const double* uj = x + static_cast<Index>(ends[2 * b + 1]) * Dim;
    double s = 0.0;
    for (int a = 0; a < Dim; ++a) s += w[a] * ui[a];
    for (int a = 0; a < Dim; ++a) s += -w[a] * uj[a];
    out[b] = s;
  });
}

template <int Dim>
void forces(const Operators& ops, const Vec& f, Vec& F) {
  const Coefficients table(ops);
  const int* outer = ops.C.outerIndexPtr();
  const int* bond = ops.C.innerIndexPtr();
  const std::uint8_t* code = ops.entry_code.data();
  const double* in = f.data();
  double* out = F.data();
  rows(static_cast<long>(ops.particles), [&, outer, bond, code, in, out](long I) {
    double s[Dim] = {};
    for (int e = outer[I]; e < outer[I + 1]; ++e) {
      const double* w = table.w[code[e]];
      const double fb = in[bond[e]];
      for (int a = 0; a < Dim; ++a) s[a] += w[a] * fb;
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

void multiply_B(const Operators& ops, const Vec& u, Vec& dl) {
  LPM_ASSERT(u.size() == ops.dofs && dl.size() == ops.bonds && u.data() != dl.data());
  if (ops.dim == 2)
    elongations<2>(ops, u, dl);
  else
    elongations<3>(ops, u, dl);
}

void multiply_Bt(const Operators& ops, const Vec& f, Vec& F) {
  LPM_ASSERT(f.size() == ops.bonds && F.size() == ops.dofs && f.data() != F.data());
  if (ops.dim == 2)
    forces<2>(ops, f, F);
  else
    forces<3>(ops, f, F);
}

}  // namespace lpm
