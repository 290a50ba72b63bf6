#include "engine/stress.hpp"

#include <algorithm>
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
  // Element by element: array temporaries here would allocate inside the time step.
  for_chunks(N, [&](Index i, Index n) {
    for (Index k = i; k < i + n; ++k) {
      const double xx = sigma[k], yy = sigma[N + k], zz = sigma[2 * N + k];
      const double yz = sigma[3 * N + k], xz = sigma[4 * N + k], xy = sigma[5 * N + k];
      const double q = (xx + yy + zz) / 3.0;
      const double a = xx - q, b = yy - q, c = zz - q;
      const double off = xy * xy + xz * xz + yz * yz;
      const double p = std::sqrt((a * a + b * b + c * c + 2.0 * off) / 6.0);
      if (!(p > 0)) {
        s1[k] = q;
        continue;
      }
      const double det = a * (b * c - yz * yz) - xy * (xy * c - yz * xz) + xz * (xy * yz - b * xz);
      const double r = std::clamp(det / (2.0 * p * p * p), -1.0, 1.0);
      s1[k] = q + 2.0 * p * std::cos(std::acos(r) / 3.0);
    }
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
