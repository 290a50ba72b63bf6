// Software prefetch for the passes over the bonds and over C's rows. Such a pass streams
// several arrays at once (a bond's two ends, its k and dl, the values it writes; C's entries
// and their codes) while its gathers of u, S or f0 keep the core's load ports busy, and the
// hardware prefetchers alone leave those streams' misses on the pass's critical path.
// Asking for each stream's line kPrefetchBonds entries ahead lets the memory traffic
// overlap the arithmetic. It changes no value: the results are the same bits. The force
// pass F = B^T f (BondScatter::forces) has none: it did not help there (docs/performance.md,
// "Designs measured and not kept").
#pragma once
#include "engine/core/types.hpp"

namespace lpm {

constexpr Index kPrefetchBonds = 256;

// For the bonds of a pass over [b, last): true once per 8 bonds, while b + kPrefetchBonds
// still lies inside the pass (no address outside the arrays is formed).
inline bool prefetch_point(Index b, Index last) {
  return (b & 7) == 0 && b + kPrefetchBonds < last;
}

template <class T>
inline void prefetch_read(const T* p) {
  __builtin_prefetch(p, 0, 3);
}
template <class T>
inline void prefetch_write(T* p) {
  __builtin_prefetch(p, 1, 3);
}

// The two ends (C^T's pairs) of the 8 bonds from bond b on: 64 bytes, which may straddle
// two lines.
inline void prefetch_ends(const int* ends, Index b) {
  prefetch_read(ends + 2 * b);
  prefetch_read(ends + 2 * b + 8);
}

}  // namespace lpm
