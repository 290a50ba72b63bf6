#include "engine/dynamics/spectral.hpp"

#include "engine/model/operators.hpp"
#include "engine/core/parallel.hpp"
#include "engine/core/spmv.hpp"
#include "engine/model/directional.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <vector>

namespace lpm {

double damage_proof_dt(const Operators& ops, int iterations, const Halo* halo) {
  Vec dl(ops.bonds), S(ops.particles), f(ops.bonds), g(ops.bonds);
  const double m_inv = 1.0 / ops.mass;
  const bool nonlocal = ops.T > 0.0;
  // The force path's kernels (InternalForce): B and B^T by direction, C by its pattern and
  // C^T as pairs where the operators allow, all with the CSR products' sums, and the
  // element-wise parts in parallel chunks: the same bits as the plain products, in less time.
  const bool factored = has_directions(ops);
  const bool unit = unit_values(ops.C) && unit_values(ops.Ct);
  const bool pairs = unit && two_per_row(ops.Ct);
  const double lambda = largest_eigenvalue(
      [&](const Vec& x, Vec& y) {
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
      },
      ops.dofs, iterations, 12345, halo);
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

double largest_eigenvalue(const std::function<void(const Vec&, Vec&)>& apply, Index n,
                          int iterations, std::uint64_t seed, const Halo* halo) {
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
  std::vector<double> alpha, beta;
  double b = 0.0;
  for (int k = 0; k < iterations; ++k) {
    owned.update(q);
    apply(q, w);
    const double a = owned.dot(q, w);
    w -= a * q + b * q_prev;
    alpha.push_back(a);
    b = owned.norm(w);
    if (b <= 1e-14 * std::abs(a)) break;  // invariant subspace found
    beta.push_back(b);
    q_prev.swap(q);
    q = w / b;
  }
  const Index m = static_cast<Index>(alpha.size());
  Eigen::MatrixXd Tm = Eigen::MatrixXd::Zero(m, m);
  for (Index i = 0; i < m; ++i) {
    Tm(i, i) = alpha[i];
    if (i + 1 < m) Tm(i, i + 1) = Tm(i + 1, i) = beta[i];
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Tm, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

}  // namespace lpm
