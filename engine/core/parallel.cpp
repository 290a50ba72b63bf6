#include "engine/core/parallel.hpp"

#include <omp.h>

#include <atomic>
#include <cstdlib>

namespace lpm {

namespace {
std::atomic<bool> chosen{false};

void apply(int n) {
  omp_set_num_threads(n);
  Eigen::setNbThreads(n);
}
}  // namespace

void set_threads(int n) {
  if (n <= 0) return;
  chosen = true;
  apply(n);
}

void set_default_threads(int n) {
  if (n > 0) apply(n);
}

int threads() { return Eigen::nbThreads(); }

Index one_thread_below(int dim) {
  // Where one and two threads break even on the reference machine (docs/threads.md,
  // tools/bench_threads.sh): the upper end of where its sittings put it, since a body a little
  // above the break-even loses less on one thread than one below it loses on two.
  return dim == 3 ? 24000 : 50000;
}

int threads_for_size(Index particles, int dim, int available) {
  return particles < one_thread_below(dim) ? 1 : std::max(1, available);
}

bool threads_chosen() {
  const char* env = std::getenv("OMP_NUM_THREADS");
  return chosen || (env && *env);
}

int step_threads(Index particles, int dim) {
  return threads_chosen() ? threads() : threads_for_size(particles, dim, threads());
}

StepThreads::StepThreads(Index particles, int dim)
    : before_(threads()), now_(step_threads(particles, dim)) {
  if (now_ != before_) apply(now_);
}

StepThreads::~StepThreads() {
  if (now_ != before_) apply(before_);
}

}  // namespace lpm
