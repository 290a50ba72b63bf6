// A sparse Cholesky factorisation A = L L^T by CHOLMOD (SuiteSparse), for the static solves
// and the shift-invert eigensolver. Always L L^T (final_ll), never L D L^T: an LDL^T
// factorisation would accept an indefinite matrix, and "not positive definite" is exactly
// how a singular or unconstrained stiffness is detected. The symbolic analysis (fill-reducing
// ordering) is kept, so a matrix with the same pattern and new values (a new damage field) is
// refactorised without it.
#pragma once
#include <memory>

#include "engine/core/types.hpp"

namespace lpm {

class CholeskyFactor {
 public:
  CholeskyFactor();
  ~CholeskyFactor();
  CholeskyFactor(CholeskyFactor&&) noexcept;
  CholeskyFactor& operator=(CholeskyFactor&&) noexcept;
  CholeskyFactor(const CholeskyFactor&) = delete;
  CholeskyFactor& operator=(const CholeskyFactor&) = delete;

  // Symbolic analysis of a symmetric matrix's pattern (both triangles stored; CHOLMOD reads
  // the upper one). Called by factorize when no analysis exists or the pattern changed.
  void analyze(const SpMat& A);
  // Numeric factorisation. Returns false when A is not (numerically) positive definite:
  // then failed_dof() is the row of A at whose pivot the factorisation stopped.
  bool factorize(const SpMat& A);
  bool ok() const;
  Index failed_dof() const;
  // CHOLMOD's cheap estimate (min diag L / max diag L)^2 of 1 / cond(A), a lower bound on
  // how ill-conditioned A is; round-off-sized for a singular matrix that factorised anyway.
  double rcond() const;
  Index size() const;

  // x = A^-1 b. The solve workspace is shared: one thread at a time per factor.
  void solve(const Vec& b, Vec& x) const;
  Vec solve(const Vec& b) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lpm
