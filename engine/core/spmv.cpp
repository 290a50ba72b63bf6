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
  // Rows r and r + 1 together: two independent sums in flight, since one row's sum is a
  // chain of dependent additions (the step's rows are short and many). Each row keeps its
  // own accumulator and order, so the result is the same bit for bit as row by row.
  // Pointers captured by value, so that the store to y cannot be read as one to them.
  auto pair = [n, outer = A.outerIndexPtr(), inner = A.innerIndexPtr(), value = A.valuePtr(),
               in = x.data(), out = y.data()](long half) {
    auto term = [&](int k) {
      if constexpr (Unit)
        return in[inner[k]];
      else
        return value[k] * in[inner[k]];
    };
    const long r = 2 * half;
    int a = outer[r];
    const int end_a = outer[r + 1];
    double s = 0.0;
    if (r + 1 < n) {
      int b = outer[r + 1];
      const int end_b = outer[r + 2];
      double t = 0.0;
      for (; a < end_a && b < end_b; ++a, ++b) {
        s += term(a);
        t += term(b);
      }
      for (; b < end_b; ++b) t += term(b);
      out[r + 1] = t;
    }
    for (; a < end_a; ++a) s += term(a);
    out[r] = s;
  };
  const long halves = (n + 1) / 2;
  // Serial runs stay out of OpenMP (a one-thread region allocates in libgomp, see
  // parallel.hpp). The parallel case is a plain static row loop: rows differ in length, and
  // the chunked kernel of for_chunks adds a per-chunk dispatch that a product this short
  // does not pay back.
  if (threads() == 1 || n < kParallelRows) {
    for (long h = 0; h < halves; ++h) pair(h);
    return;
  }
#pragma omp parallel for schedule(static)
  for (long h = 0; h < halves; ++h) pair(h);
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
