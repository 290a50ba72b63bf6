#include "engine/core/spmv.hpp"

#include "engine/core/parallel.hpp"

namespace lpm {

namespace {
// Below this many rows a product stays serial: an OpenMP region costs more than it saves.
constexpr long kParallelRows = 4096;

template <bool Unit>
void rows(const SpMat& A, const Vec& x, Vec& y) {
  LPM_ASSERT(A.isCompressed() && A.cols() == x.size() && A.rows() == y.size());
  LPM_ASSERT(x.data() != y.data());
  const long n = static_cast<long>(A.rows());
  // Pointers captured by value, so that the store to y cannot be read as one to them.
  auto row = [outer = A.outerIndexPtr(), inner = A.innerIndexPtr(), value = A.valuePtr(),
              in = x.data(), out = y.data()](long r) {
    double s = 0.0;
    for (int k = outer[r]; k < outer[r + 1]; ++k) {
      if constexpr (Unit)
        s += in[inner[k]];
      else
        s += value[k] * in[inner[k]];
    }
    out[r] = s;
  };
  // Serial runs stay out of OpenMP (a one-thread region allocates in libgomp, see
  // parallel.hpp). The parallel case is a plain static row loop: rows differ in length, and
  // the chunked kernel of for_chunks adds a per-chunk dispatch that a product this short
  // does not pay back.
  if (threads() == 1 || n < kParallelRows) {
    for (long r = 0; r < n; ++r) row(r);
    return;
  }
#pragma omp parallel for schedule(static)
  for (long r = 0; r < n; ++r) row(r);
}
}  // namespace

void multiply(const SpMat& A, const Vec& x, Vec& y) { rows<false>(A, x, y); }

void multiply_pairs(const SpMat& A, const Vec& x, Vec& y) {
  LPM_ASSERT(A.isCompressed() && A.cols() == x.size() && A.rows() == y.size());
  LPM_ASSERT(x.data() != y.data() && A.nonZeros() == 2 * A.rows());
  const long n = static_cast<long>(A.rows());
  // 0.0 + a + b, in the order of multiply_pattern's accumulator, so -0.0 rounds the same way.
  auto row = [inner = A.innerIndexPtr(), in = x.data(), out = y.data()](long r) {
    out[r] = 0.0 + in[inner[2 * r]] + in[inner[2 * r + 1]];
  };
  if (threads() == 1 || n < kParallelRows) {
    for (long r = 0; r < n; ++r) row(r);
    return;
  }
#pragma omp parallel for schedule(static)
  for (long r = 0; r < n; ++r) row(r);
}

void multiply_pattern(const SpMat& A, const Vec& x, Vec& y) { rows<true>(A, x, y); }

bool two_per_row(const SpMat& A) {
  if (!A.isCompressed()) return false;
  const int* outer = A.outerIndexPtr();
  for (Index r = 0; r <= A.rows(); ++r)
    if (outer[r] != 2 * r) return false;
  return true;
}

bool unit_values(const SpMat& A) {
  if (!A.isCompressed()) return false;  // valuePtr() has gaps then
  const double* v = A.valuePtr();
  for (Index k = 0; k < A.nonZeros(); ++k)
    if (v[k] != 1.0) return false;
  return true;
}

}  // namespace lpm
