#include "engine/core/parallel.hpp"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>

namespace lpm {

namespace {
std::atomic<bool> chosen{false};
// The count a large body steps on: set by set_threads / set_default_threads, else the
// OpenMP default read once, before any StepThreads lowers the current count.
std::atomic<int> available{0};

void apply(int n) {
  omp_set_num_threads(n);
  Eigen::setNbThreads(n);
}
}  // namespace

void set_threads(int n) {
  if (n <= 0) return;
  chosen = true;
  available = n;
  apply(n);
}

void set_default_threads(int n) {
  if (n <= 0) return;
  available = n;
  apply(n);
}

int available_threads() {
  int n = available.load();
  if (n <= 0) {
    n = std::max(1, threads());
    int none = 0;
    available.compare_exchange_strong(none, n);
    n = available.load();
  }
  return n;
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
  // Set at all, as libgomp reads it (an empty or bad value leaves its default: still the
  // user's setting, not lpm's to change).
  return chosen || std::getenv("OMP_NUM_THREADS") != nullptr;
}

int step_threads(Index particles, int dim) {
  const int all = available_threads();
  return threads_chosen() ? all : threads_for_size(particles, dim, all);
}

StepThreads::StepThreads(Index particles, int dim) {
  available_threads();  // OpenMP's default is read before a scope lowers the count
  before_ = threads();
  now_ = step_threads(particles, dim);
  if (now_ != before_) apply(now_);
}

StepThreads::~StepThreads() {
  if (now_ != before_) apply(before_);
}

}  // namespace lpm
