#include "engine/core/parallel.hpp"

#include <omp.h>

namespace lpm {

void set_threads(int n) {
  if (n <= 0) return;
  omp_set_num_threads(n);
  Eigen::setNbThreads(n);
}

int threads() { return Eigen::nbThreads(); }

}  // namespace lpm
