#include "engine/matrix/cholesky.hpp"

#include <cholmod.h>

#include <cstdint>
#include <cstring>

namespace lpm {

struct CholeskyFactor::Impl {
  cholmod_common common;
  cholmod_factor* L = nullptr;
  cholmod_dense* x = nullptr;  // solve workspace, reused
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;
  Index n = -1;
  std::uint64_t pattern = 0;  // hash of the analysed sparsity pattern
  bool ok = false;
  Index failed = -1;

  Impl() {
    cholmod_start(&common);
    common.print = 0;  // failures become lpm::Error with our own message
    common.final_ll = 1;
  }
  ~Impl() {
    cholmod_free_dense(&x, &common);
    cholmod_free_dense(&y, &common);
    cholmod_free_dense(&e, &common);
    cholmod_free_factor(&L, &common);
    cholmod_finish(&common);
  }

  // A view of A without a copy. A row-major (CSR) symmetric matrix is its own transpose, so
  // its arrays read as CSC describe the same matrix; stype = 1 uses the upper triangle.
  cholmod_sparse view(const SpMat& A) const {
    LPM_ASSERT(A.isCompressed() && A.rows() == A.cols());
    cholmod_sparse s;
    std::memset(&s, 0, sizeof s);
    s.nrow = s.ncol = static_cast<size_t>(A.rows());
    s.nzmax = static_cast<size_t>(A.nonZeros());
    s.p = const_cast<int*>(A.outerIndexPtr());
    s.i = const_cast<int*>(A.innerIndexPtr());
    s.x = const_cast<double*>(A.valuePtr());
    s.stype = 1;
    s.itype = CHOLMOD_INT;
    s.xtype = CHOLMOD_REAL;
    s.dtype = CHOLMOD_DOUBLE;
    s.sorted = 1;
    s.packed = 1;
    return s;
  }
};

namespace {
// FNV-1a over the size and index arrays: a new pattern of the same size needs a new analysis.
std::uint64_t pattern_hash(const SpMat& A) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](std::uint64_t v) {
    h ^= v;
    h *= 1099511628211ull;
  };
  mix(static_cast<std::uint64_t>(A.rows()));
  for (Index i = 0; i <= A.outerSize(); ++i) mix(static_cast<std::uint64_t>(A.outerIndexPtr()[i]));
  for (Index k = 0; k < A.nonZeros(); ++k) mix(static_cast<std::uint64_t>(A.innerIndexPtr()[k]));
  return h;
}
}  // namespace

CholeskyFactor::CholeskyFactor() : impl_(std::make_unique<Impl>()) {}
CholeskyFactor::~CholeskyFactor() = default;
CholeskyFactor::CholeskyFactor(CholeskyFactor&&) noexcept = default;
CholeskyFactor& CholeskyFactor::operator=(CholeskyFactor&&) noexcept = default;

namespace {
// CHOLMOD views compressed storage only: A itself, or a compressed copy kept in storage.
const SpMat* compressed(const SpMat& A, SpMat& storage) {
  if (A.isCompressed()) return &A;
  storage = A;
  storage.makeCompressed();
  return &storage;
}
}  // namespace

void CholeskyFactor::analyze(const SpMat& A) {
  LPM_REQUIRE(A.rows() == A.cols(), "Cholesky factorisation of a non-square matrix (", A.rows(),
              " x ", A.cols(), ")");
  SpMat storage;
  const SpMat* M = compressed(A, storage);
  cholmod_sparse s = impl_->view(*M);
  cholmod_free_factor(&impl_->L, &impl_->common);
  impl_->L = cholmod_analyze(&s, &impl_->common);
  LPM_REQUIRE(impl_->L != nullptr, "CHOLMOD analysis failed (status ", impl_->common.status,
              "; out of memory for ", A.rows(), " unknowns?)");
  impl_->n = A.rows();
  impl_->pattern = pattern_hash(*M);
  impl_->ok = false;
}

bool CholeskyFactor::factorize(const SpMat& A) {
  SpMat storage;
  const SpMat* M = compressed(A, storage);
  if (!impl_->L || impl_->n != M->rows() || impl_->pattern != pattern_hash(*M)) analyze(*M);
  cholmod_sparse s = impl_->view(*M);
  const int done = cholmod_factorize(&s, impl_->L, &impl_->common);
  LPM_REQUIRE(done && impl_->common.status >= CHOLMOD_OK, "CHOLMOD factorisation failed (status ",
              impl_->common.status, "; out of memory for ", A.rows(), " unknowns?)");
  // NOT_POSDEF leaves minor < n; the DSMALL warning (a tiny pivot) is left to rcond().
  impl_->ok = impl_->L->minor == impl_->L->n;
  impl_->failed = -1;
  if (!impl_->ok) {
    // L->minor is a column of the permuted matrix; Perm maps it back to a row of A.
    const auto* perm = static_cast<const int*>(impl_->L->Perm);
    const size_t k = impl_->L->minor < impl_->L->n ? impl_->L->minor : 0;
    impl_->failed = perm ? perm[k] : static_cast<Index>(k);
  }
  return impl_->ok;
}

bool CholeskyFactor::ok() const { return impl_->ok; }
Index CholeskyFactor::failed_dof() const { return impl_->failed; }
Index CholeskyFactor::size() const { return impl_->n; }

double CholeskyFactor::rcond() const {
  LPM_REQUIRE(impl_->ok, "rcond of a failed or missing factorisation");
  return cholmod_rcond(impl_->L, &impl_->common);
}

void CholeskyFactor::solve(const Vec& b, Vec& x) const {
  LPM_REQUIRE(impl_->ok, "solve with a failed or missing Cholesky factorisation");
  LPM_REQUIRE(b.size() == impl_->n, "right-hand side has ", b.size(), " entries, expected ",
              impl_->n);
  cholmod_dense B;
  std::memset(&B, 0, sizeof B);
  B.nrow = B.d = static_cast<size_t>(b.size());
  B.ncol = 1;
  B.nzmax = B.nrow;
  B.x = const_cast<double*>(b.data());
  B.xtype = CHOLMOD_REAL;
  B.dtype = CHOLMOD_DOUBLE;
  const int done = cholmod_solve2(CHOLMOD_A, impl_->L, &B, nullptr, &impl_->x, nullptr, &impl_->y,
                                  &impl_->e, &impl_->common);
  LPM_REQUIRE(done, "CHOLMOD solve failed (status ", impl_->common.status, ")");
  x.resize(b.size());
  std::memcpy(x.data(), impl_->x->x, sizeof(double) * static_cast<size_t>(b.size()));
}

Vec CholeskyFactor::solve(const Vec& b) const {
  Vec x;
  solve(b, x);
  return x;
}

}  // namespace lpm
