// STREAM triad a = b + s c (McCalpin), OpenMP, arrays far larger than the last-level cache.
// Bandwidth counts 24 bytes per element (two reads, one write, no write-allocate), the
// STREAM convention, which bytes_per_step() in common.hpp follows too.
#pragma once
#include <omp.h>

#include <algorithm>
#include <memory>
#include <vector>

#include "bench/common.hpp"

namespace lpm::bench {

struct StreamResult {
  double best_gbs = 0, median_gbs = 0;
  std::size_t elements = 0;
  int threads = 1;
};

inline StreamResult stream_triad(int threads, std::size_t n = std::size_t(1) << 25, int reps = 10) {
  // 3 x 2^25 doubles = 768 MiB: far beyond any cache.
  std::unique_ptr<double[]> a(new double[n]), b(new double[n]), c(new double[n]);
  const long ln = static_cast<long>(n);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (long i = 0; i < ln; ++i) {  // first touch by the threads that use the pages
    a[i] = 0.0;
    b[i] = 1.0;
    c[i] = 2.0;
  }
  const double s = 3.0;
  std::vector<double> gbs;
  for (int r = 0; r < reps + 1; ++r) {
    const double t0 = now();
    double* __restrict pa = a.get();
    const double* __restrict pb = b.get();
    const double* __restrict pc = c.get();
#pragma omp parallel for schedule(static) num_threads(threads)
    for (long i = 0; i < ln; ++i) pa[i] = pb[i] + s * pc[i];
    const double t = now() - t0;
    if (r > 0) gbs.push_back(24.0 * static_cast<double>(n) / t / 1e9);
  }
  volatile double sink = a[n / 2];  // keep the loop
  (void)sink;
  StreamResult res;
  res.best_gbs = *std::max_element(gbs.begin(), gbs.end());
  res.median_gbs = median(gbs);
  res.elements = n;
  res.threads = threads;
  return res;
}

}  // namespace lpm::bench
