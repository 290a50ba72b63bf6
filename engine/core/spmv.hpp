// The sparse matrix-vector products of the time step (C and C^T; B and B^T go by bond
// direction, engine/model/directional.hpp, with the same sums), y = A x, on the CSR arrays of a
// row-major Eigen matrix: one accumulator per row in the order of the row's entries, the
// same sums as Eigen's product when neither is contracted into fused multiply-adds (this
// file is compiled with -ffp-contract=off; so the same bits, on any thread count), with a static
// OpenMP row split instead of Eigen's per-row iterator and dynamic schedule, which are
// slower on the step's short rows (docs/performance.md compares the two).
#pragma once
#include "engine/core/types.hpp"

namespace lpm {

void multiply(const SpMat& A, const Vec& x, Vec& y);

// y = A x for a matrix whose stored values are all 1 (the incidence C and its transpose):
// the values are not read, a third of the bytes per entry. 1 * x_j is x_j exactly, so the
// sums are those of multiply(), bit for bit.
void multiply_pattern(const SpMat& A, const Vec& x, Vec& y);

// y = A x for a 0/1 matrix with exactly two entries per row (C^T: the two ends of a bond):
// y_r = 0 + x_i + x_j unrolled, without the row pointers, the sums of multiply_pattern.
void multiply_pairs(const SpMat& A, const Vec& x, Vec& y);

// True when A is compressed and every stored value is exactly 1.
bool unit_values(const SpMat& A);
// True when A is compressed and every row holds exactly two entries.
bool two_per_row(const SpMat& A);

}  // namespace lpm
