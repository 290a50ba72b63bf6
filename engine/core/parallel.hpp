// Element-wise kernels over chunks in parallel. Chunk boundaries are multiples of 64, so the
// same elements take the same (SIMD or scalar) path whatever the thread count, and results
// are bitwise identical across thread counts.
#pragma once
#include <algorithm>

#include "engine/core/types.hpp"

namespace lpm {

void set_threads(int n);  // OpenMP and Eigen; n <= 0 keeps the default
int threads();

template <class Kernel>
void for_chunks(Index n, Kernel&& kernel) {
  constexpr Index align = 64;
  const int nthreads = threads();
  const Index nchunks = std::max<Index>(1, std::min<Index>(4 * nthreads, (n + 4095) / 4096));
  const Index chunk = ((n + nchunks - 1) / nchunks + align - 1) / align * align;
  // A serial run stays out of OpenMP: libgomp allocates (and frees) a team for every
  // parallel region that runs on one thread, i.e. a heap allocation inside the time step.
  if (nchunks == 1 || nthreads == 1) {
    for (Index c = 0; c < nchunks; ++c) {
      const Index begin = c * chunk;
      const Index len = std::min(chunk, n - begin);
      if (len > 0) kernel(begin, len);
    }
    return;
  }
#pragma omp parallel for schedule(static)
  for (Index c = 0; c < nchunks; ++c) {
    const Index begin = c * chunk;
    const Index len = std::min(chunk, n - begin);
    if (len > 0) kernel(begin, len);
  }
}

}  // namespace lpm
