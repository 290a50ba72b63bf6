// Element-wise kernels over chunks in parallel. Chunk boundaries are multiples of 64, so the
// same elements take the same (SIMD or scalar) path whatever the thread count, and results
// are bitwise identical across thread counts.
#pragma once
#include <algorithm>
#include <vector>

#include "engine/core/types.hpp"

namespace lpm {

void set_threads(int n);  // OpenMP and Eigen, the user's choice; n <= 0 keeps the default
// A default count (e.g. a process's share of the machine's cores under mpirun): not a choice,
// so threads_for_size may still lower it.
void set_default_threads(int n);
int threads();  // the current count (1 inside a small body's run)
// The count the engine may use: the last set_threads / set_default_threads, else OpenMP's
// default as it was before any StepThreads.
int available_threads();

// Threads by size (docs/threads.md). Below a crossover particle count a step is faster on one
// thread: the wake-up and join of the threads at each of its parallel loops cost more than
// the work they share. Measured per dimension on this project's reference machine.
Index one_thread_below(int dim);
// The threads a step of `particles` particles in `dim` dimensions takes by default: 1 below
// the crossover, else `available`.
int threads_for_size(Index particles, int dim, int available);
// True when the count was chosen: set_threads was called (lpm --threads), or OMP_NUM_THREADS
// is set. A chosen count is kept whatever the size.
bool threads_chosen();
// The threads a step of that size runs on: threads_for_size of available_threads(), unless
// chosen (then available_threads()).
int step_threads(Index particles, int dim);

// For the scope of a run: step_threads(particles, dim) threads, the count before restored on
// exit. Results do not depend on it (for_chunks below).
class StepThreads {
 public:
  StepThreads(Index particles, int dim);
  ~StepThreads();
  StepThreads(const StepThreads&) = delete;
  StepThreads& operator=(const StepThreads&) = delete;

 private:
  int before_ = 0, now_ = 0;
};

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

// A run of consecutive indices [begin, begin + count).
struct IndexRun {
  Index begin, count;
};

// kernel(first, last) over every run, the runs shared among the threads (dynamically: they
// differ in length); on one thread, or for a few runs, serially and outside OpenMP. Each
// index's work must not depend on the run it sits in (results then do not depend on the
// thread count).
template <class Kernel>
void for_runs(const std::vector<IndexRun>& runs, Kernel&& kernel) {
  const long n = static_cast<long>(runs.size());
  if (threads() == 1 || n < 8) {
    for (long r = 0; r < n; ++r) kernel(runs[r].begin, runs[r].begin + runs[r].count);
    return;
  }
#pragma omp parallel for schedule(dynamic, 4)
  for (long r = 0; r < n; ++r) kernel(runs[r].begin, runs[r].begin + runs[r].count);
}

}  // namespace lpm
