#include "engine/dynamics/spectral.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "engine/core/interrupt.hpp"
#include "engine/core/parallel.hpp"
#include "engine/core/spmv.hpp"
#include "engine/model/directional.hpp"
#include "engine/model/operators.hpp"

namespace lpm {

double damage_proof_dt(const Operators& ops, const Halo* halo) {
  if (ops.T <= 0.0 && has_directions(ops)) return damage_proof_dt_bound(ops, halo);
  return damage_proof_dt_lanczos(ops, kDamageProofSteps, halo);
}

double local_stiffness_bound(const Operators& ops, const Halo* halo) {
  LPM_REQUIRE(has_directions(ops), "local_stiffness_bound needs the operators' direction codes");
  // A_I = sum over I's bonds of k_b n_b n_b^T (the sign of n drops out), its largest
  // eigenvalue bounded by its largest Gershgorin row sum (docs/theory.md §6).
  const int dim = ops.dim;
  const int* outer = ops.C.outerIndexPtr();
  const int* bond = ops.C.innerIndexPtr();
  const std::uint8_t* code = ops.entry_code.data();
  const double* k = ops.k.data();
  std::vector<std::array<double, 3>> n(ops.half_normal.size());
  for (std::size_t d = 0; d < n.size(); ++d)
    for (int a = 0; a < 3; ++a) n[d][a] = 2.0 * ops.half_normal[d][a];  // exact
  double best = 0.0;
  const Index N = ops.particles;
#pragma omp parallel for schedule(static) reduction(max : best) if (N >= 4096 && threads() > 1)
  for (Index I = 0; I < N; ++I) {
    double A[3][3] = {};
    for (int e = outer[I]; e < outer[I + 1]; ++e) {
      const auto& nb = n[code[e] & Operators::kDirection];
      const double kb = k[bond[e]];
      for (int a = 0; a < dim; ++a)
        for (int c = a; c < dim; ++c) A[a][c] += kb * nb[a] * nb[c];
    }
    for (int a = 0; a < dim; ++a) {
      double row = A[a][a];
      for (int c = 0; c < dim; ++c)
        if (c != a) row += std::abs(c > a ? A[a][c] : A[c][a]);
      best = std::max(best, row);
    }
  }
  if (halo) best = halo->max(best);
  // The sums round (at most 18 terms, relative error < 1e-14): kept on the safe side.
  return best * (1.0 + 1e-12) / ops.mass;
}

double damage_proof_dt_bound(const Operators& ops, const Halo* halo) {
  const double lambda = local_stiffness_bound(ops, halo);
  return lambda > 0.0 ? 2.0 / std::sqrt(lambda) : std::numeric_limits<double>::infinity();
}

double damage_proof_dt_lanczos(const Operators& ops, int iterations, const Halo* halo,
                               bool extrapolate) {
  Vec dl(ops.bonds), S(ops.particles), f(ops.bonds), g(ops.bonds);
  const double m_inv = 1.0 / ops.mass;
  const bool nonlocal = ops.T > 0.0;
  // The force path's kernels (InternalForce): B and B^T by direction, C by its pattern and
  // C^T as pairs where the operators allow, all with the CSR products' sums, and the
  // element-wise parts in parallel chunks: the same bits as the plain products, in less time.
  const bool factored = has_directions(ops);
  const bool unit = unit_values(ops.C) && unit_values(ops.Ct);
  const bool pairs = unit && two_per_row(ops.Ct);
  const auto apply = [&](const Vec& x, Vec& y) {
        if (factored) multiply_B(ops, x, dl); else multiply(ops.B, x, dl);
        if (nonlocal) {
          if (unit) multiply_pattern(ops.C, dl, S); else multiply(ops.C, dl, S);
          if (halo) halo->update_ghosts(S.data(), 1);  // a ghost's row of C is partial
          if (pairs) multiply_pairs(ops.Ct, S, g);
          else if (unit) multiply_pattern(ops.Ct, S, g);
          else multiply(ops.Ct, S, g);
          const double T = ops.T;
          for_chunks(ops.bonds, [&](Index i, Index n) {
            f.segment(i, n) = 2.0 * ops.k.segment(i, n).cwiseProduct(dl.segment(i, n));
            f.segment(i, n) += T * g.segment(i, n);
          });
        } else {
          for_chunks(ops.bonds, [&](Index i, Index n) {
            f.segment(i, n) = 2.0 * ops.k.segment(i, n).cwiseProduct(dl.segment(i, n));
          });
        }
        if (factored) multiply_Bt(ops, f, y); else multiply(ops.Bt, f, y);
        for_chunks(ops.dofs, [&](Index i, Index n) { y.segment(i, n) *= m_inv; });
      };
  const double lambda = extrapolate ? largest_eigenvalue_extrapolated(apply, ops.dofs, iterations, 12345, halo)
                                    : largest_eigenvalue(apply, ops.dofs, iterations, 12345, halo);
  return 2.0 / std::sqrt(lambda);
}

namespace {
// Lanczos over the owned entries of a distributed vector (all entries without a halo).
struct Owned {
  const Halo* halo;
  Index begin, end;  // owned entries
  int width;
  double dot(const Vec& a, const Vec& b) const {
    if (!halo) return a.dot(b);
    return halo->sum(a.segment(begin, end - begin).dot(b.segment(begin, end - begin)));
  }
  double norm(const Vec& a) const { return halo ? std::sqrt(dot(a, a)) : a.norm(); }
  void update(Vec& x) const {
    if (halo) halo->update_ghosts(x.data(), width);
  }
};
}  // namespace

namespace {
// The Lanczos tridiagonal of apply from a seeded start (alpha diagonal, beta off-diagonal).
// Returns false when the iteration stopped early on an invariant subspace (its Ritz values
// are then eigenvalues).
bool lanczos(const std::function<void(const Vec&, Vec&)>& apply, Index n, int iterations,
             std::uint64_t seed, const Halo* halo, std::vector<double>& alpha, std::vector<double>& beta) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Vec q(n), q_prev = Vec::Zero(n), w(n);
  Owned owned{halo, 0, n, 1};
  if (halo) {
    LPM_REQUIRE(halo->local_count() > 0 && n % halo->local_count() == 0,
                "largest_eigenvalue: ", n, " unknowns do not divide over ", halo->local_count(), " particles");
    owned.width = static_cast<int>(n / halo->local_count());
    owned.begin = halo->owned_begin() * owned.width;
    owned.end = halo->owned_end() * owned.width;
    // The whole body's start vector: draw it all, keep this part's entries.
    const double whole = halo->max(static_cast<double>(halo->global_index(halo->local_count() - 1) + 1));
    std::vector<double> local_of(static_cast<std::size_t>(whole) * owned.width);
    for (double& r : local_of) r = uni(rng);
    for (Index p = 0; p < halo->local_count(); ++p)
      for (int a = 0; a < owned.width; ++a)
        q[p * owned.width + a] = local_of[halo->global_index(p) * owned.width + a];
  } else {
    LPM_REQUIRE(n > 0, "largest_eigenvalue of an empty operator");
    for (Index i = 0; i < n; ++i) q[i] = uni(rng);
  }
  if (halo) q /= owned.norm(q); else q.normalize();
  // Plain Lanczos (three vectors): loss of orthogonality only adds ghost copies of converged
  // Ritz values; it does not spoil the largest one, and memory stays O(n) for 10^6 particles.
  alpha.clear();
  beta.clear();
  double b = 0.0;
  for (int k = 0; k < iterations; ++k) {
    check_interrupt("the Lanczos estimate of the stable time step");
    owned.update(q);
    apply(q, w);
    const double a = owned.dot(q, w);
    w -= a * q + b * q_prev;
    alpha.push_back(a);
    b = owned.norm(w);
    // Overflow (a stiffness or mass near the limits of double) would give Ritz values of
    // NaN, and a stable step of NaN, without this.
    LPM_REQUIRE(std::isfinite(a) && std::isfinite(b),
                "the Lanczos estimate of the stable time step overflowed at step ", k + 1,
                " (Rayleigh quotient ", a,
                "): the stiffness over the mass (E, rho, Dp) is beyond the range of double");
    if (b <= 1e-14 * std::abs(a)) return false;  // invariant subspace found
    beta.push_back(b);
    q_prev.swap(q);
    q = w / b;
  }
  return true;
}

// The largest Ritz value of the leading m x m block of the tridiagonal.
double ritz_max(const std::vector<double>& alpha, const std::vector<double>& beta, Index m) {
  Eigen::MatrixXd Tm = Eigen::MatrixXd::Zero(m, m);
  for (Index i = 0; i < m; ++i) {
    Tm(i, i) = alpha[i];
    if (i + 1 < m) Tm(i, i + 1) = Tm(i + 1, i) = beta[i];
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Tm, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}
}  // namespace

double largest_eigenvalue(const std::function<void(const Vec&, Vec&)>& apply, Index n,
                          int iterations, std::uint64_t seed, const Halo* halo) {
  std::vector<double> alpha, beta;
  lanczos(apply, n, iterations, seed, halo, alpha, beta);
  return ritz_max(alpha, beta, static_cast<Index>(alpha.size()));
}

double largest_eigenvalue_extrapolated(const std::function<void(const Vec&, Vec&)>& apply, Index n,
                                       int iterations, std::uint64_t seed, const Halo* halo) {
  LPM_REQUIRE(iterations >= 8 && iterations % 4 == 0, "largest_eigenvalue_extrapolated: ",
              iterations, " iterations (a multiple of 4, at least 8, expected)");
  std::vector<double> alpha, beta;
  if (!lanczos(apply, n, iterations, seed, halo, alpha, beta))
    return ritz_max(alpha, beta, static_cast<Index>(alpha.size()));  // exact: nothing to extrapolate
  const Index k = iterations;
  const double t1 = ritz_max(alpha, beta, k / 4), t2 = ritz_max(alpha, beta, k / 2),
               t3 = ritz_max(alpha, beta, k);
  const double d1 = t2 - t1, d2 = t3 - t2;  // Ritz values rise with k
  if (!(d2 > 0.0)) return t3;
  // On a continuous top of the spectrum the error falls as 1/k^2, so each doubling of k
  // divides the increment by 4 and the remaining error is d2 / 3; faster convergence (a
  // discrete top, ratio r > 4) leaves d2 / (r - 1). Never more than the 1/k^2 correction.
  const double r = std::max(d1 / d2, 4.0);
  return t3 + d2 / (r - 1.0);
}

}  // namespace lpm
