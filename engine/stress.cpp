#include "engine/stress.hpp"

#include <cmath>

#include "engine/parallel.hpp"

namespace lpm {

void particle_stress(const Operators& ops, const Vec& f0, Vec& sigma) {
  sigma.noalias() = ops.P * f0;  // Eq. 18
}

void max_principal(const Vec& sigma, int dim, Index N, Eigen::Ref<Arr> s1) {
  auto comp = [&](int c, Index i, Index n) { return sigma.segment(c * N + i, n).array(); };
  if (dim == 2) {
    for_chunks(N, [&](Index i, Index n) {
      const auto xx = comp(0, i, n), yy = comp(1, i, n), xy = comp(2, i, n);
      s1.segment(i, n) = 0.5 * (xx + yy) + (0.25 * (xx - yy).square() + xy.square()).sqrt();
    });
    return;
  }
  // Largest eigenvalue of a symmetric 3x3 matrix, trigonometric form: with q = tr/3,
  // p = sqrt(|A - qI|_F^2 / 6), r = det((A - qI)/p)/2: lambda_1 = q + 2 p cos(acos(r)/3).
  for_chunks(N, [&](Index i, Index n) {
    const auto xx = comp(0, i, n), yy = comp(1, i, n), zz = comp(2, i, n);
    const auto yz = comp(3, i, n), xz = comp(4, i, n), xy = comp(5, i, n);
    const Arr q = (xx + yy + zz) / 3.0;
    const Arr a = xx - q, b = yy - q, c = zz - q;
    const Arr off = xy.square() + xz.square() + yz.square();
    const Arr p = ((a.square() + b.square() + c.square() + 2.0 * off) / 6.0).sqrt();
    const Arr det = a * (b * c - yz.square()) - xy * (xy * c - yz * xz) + xz * (xy * yz - b * xz);
    const Arr safe_p = (p > 0).select(p, 1.0);
    const Arr r = (det / (2.0 * safe_p.cube())).max(-1.0).min(1.0);
    s1.segment(i, n) = (p > 0).select(q + 2.0 * p * (r.acos() / 3.0).cos(), q);
  });
}

Vec to_voigt_rows(const Vec& sigma, int voigt, Index N, const Arr* D) {
  Vec out(voigt * N);
  for (Index I = 0; I < N; ++I) {
    const double scale = D ? 1.0 - (*D)[I] : 1.0;  // Eq. 4
    for (int c = 0; c < voigt; ++c) out[I * voigt + c] = scale * sigma[c * N + I];
  }
  return out;
}

}  // namespace lpm
