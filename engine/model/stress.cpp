#include "engine/model/stress.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "engine/core/parallel.hpp"
#include "engine/core/spmv.hpp"

namespace lpm {

void particle_stress(const Operators& ops, const Vec& f0, Vec& sigma) {
  // Eq. 18. (Taking the voigt rows of a particle together, to gather its bond forces once,
  // was measured slower in 3D: 6 row streams defeat the prefetcher.)
  multiply(ops.P, f0, sigma);
}

namespace {
// Largest principal value of particle k's plane stress, closed form.
inline double principal_2d(const Vec& sigma, Index N, Index k) {
  const double xx = sigma[k], yy = sigma[N + k], xy = sigma[2 * N + k];
  return 0.5 * (xx + yy) + std::sqrt(0.25 * (xx - yy) * (xx - yy) + xy * xy);
}

// Largest eigenvalue of a symmetric 3x3 matrix, trigonometric form: with q = tr/3,
// p = sqrt(|A - qI|_F^2 / 6), r = det((A - qI)/p)/2: lambda_1 = q + 2 p cos(acos(r)/3).
struct Deviator {
  double q, p, a, b, c, yz, xz, xy;  // q, p; the diagonal of A - qI; the shear components
};
inline Deviator deviator_3d(const Vec& sigma, Index N, Index k) {
  Deviator d;
  d.q = (sigma[k] + sigma[N + k] + sigma[2 * N + k]) / 3.0;
  d.a = sigma[k] - d.q, d.b = sigma[N + k] - d.q, d.c = sigma[2 * N + k] - d.q;
  d.yz = sigma[3 * N + k], d.xz = sigma[4 * N + k], d.xy = sigma[5 * N + k];
  const double off = d.xy * d.xy + d.xz * d.xz + d.yz * d.yz;
  d.p = std::sqrt((d.a * d.a + d.b * d.b + d.c * d.c + 2.0 * off) / 6.0);
  return d;
}
inline double largest_3d(const Deviator& d) {
  if (!(d.p > 0)) return d.q;
  const double det = d.a * (d.b * d.c - d.yz * d.yz) - d.xy * (d.xy * d.c - d.yz * d.xz) +
                     d.xz * (d.xy * d.yz - d.b * d.xz);
  const double r = std::clamp(det / (2.0 * d.p * d.p * d.p), -1.0, 1.0);
  return d.q + 2.0 * d.p * std::cos(std::acos(r) / 3.0);
}
}  // namespace

// Element by element: array temporaries here would allocate inside the time step.
void max_principal(const Vec& sigma, int dim, Index N, Eigen::Ref<Arr> s1) {
  for_chunks(N, [&](Index i, Index n) {
    for (Index k = i; k < i + n; ++k)
      s1[k] = dim == 2 ? principal_2d(sigma, N, k) : largest_3d(deviator_3d(sigma, N, k));
  });
}

Index raise_history(const Vec& sigma, int dim, Index N, double strength, Eigen::Ref<Arr> sigma_t,
                    std::vector<unsigned char>& grew) {
  std::atomic<Index> count{0};
  for_chunks(N, [&](Index i, Index n) {
    Index c = 0;
    for (Index k = i; k < i + n; ++k) {
      grew[k] = 0;
      double s1;
      if (dim == 2) {
        s1 = principal_2d(sigma, N, k);
      } else {
        const Deviator d = deviator_3d(sigma, N, k);
        // lambda_1 = q + 2 p cos(acos(r)/3) <= q + 2 p, and rounding keeps that order, so
        // when the bound cannot raise the history the eigenvalue is not needed (exact skip).
        if (!(d.q + 2.0 * d.p > sigma_t[k])) continue;
        s1 = largest_3d(d);
      }
      if (!(s1 > sigma_t[k])) continue;
      sigma_t[k] = s1;
      if (s1 > strength) {
        grew[k] = 1;
        ++c;
      }
    }
    count.fetch_add(c, std::memory_order_relaxed);
  });
  return count;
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
