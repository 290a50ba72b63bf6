// Threads by size (engine/core/parallel.hpp, docs/threads.md).
#include <doctest/doctest.h>

#include "engine/core/parallel.hpp"

using namespace lpm;

TEST_SUITE("parallel") {
  TEST_CASE("a body below the crossover steps on one thread, a larger one on all available") {
    // The crossovers are measured (docs/threads.md: one and two threads break even at about
    // 50000 particles in 2D, 24000 in 3D); what must hold whatever their values: one thread
    // below, all above, a 3D particle carrying more work than a 2D one.
    for (int dim : {2, 3}) {
      const Index c = one_thread_below(dim);
      CHECK(c > 0);
      CHECK(threads_for_size(1, dim, 2) == 1);
      CHECK(threads_for_size(c - 1, dim, 2) == 1);
      CHECK(threads_for_size(c, dim, 2) == 2);
      CHECK(threads_for_size(100 * c, dim, 8) == 8);
      CHECK(threads_for_size(100 * c, dim, 1) == 1);
      CHECK(threads_for_size(100 * c, dim, 0) == 1);
    }
    CHECK(one_thread_below(3) < one_thread_below(2));
  }

}  // TEST_SUITE
