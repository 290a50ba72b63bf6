// Warming the heap before a large body is built (docs/memory.md). On this kind of virtual
// machine the first touch of fresh memory is the dearest part of setting up a large body:
// each new page is a fault the kernel serves by zeroing it, and one thread faulting alone
// gets 0.4-4 GB/s where two threads together get 2-13 GB/s. Most of what the set-up
// touches first is filled by one thread (the bond list, the counting sort of C, Eigen's
// zeroed vectors, copies), so lpm faults the whole set-up's memory in on every thread first
// and gives it back to the heap, where those allocations then find it.
#pragma once
#include <cstddef>

namespace lpm::scripting {

// The heap a body of `particles` grid cells with `bonds_per_particle` bonds each needs at
// the peak of its set-up: lattice, the simulation's copy, operators, state, the time-step
// estimate's vectors and the first output frame (the estimate is in heap.cpp).
std::size_t set_up_bytes(double particles, int bonds_per_particle);

// Faults `bytes` of heap in on all threads and frees them again, when that can help: for
// 64 MiB or more, with two or more threads, and with the heap keeping what is freed (lpm's own
// GLIBC_TUNABLES, mmap_max=0 and a trim_threshold above `bytes`; main.cpp). At most half of the
// memory the system has available, and only what the heap's free blocks lack; never with
// LPM_WARM_HEAP=0 in the environment. Returns the bytes touched (0 when it did nothing).
std::size_t warm_heap(std::size_t bytes);

}  // namespace lpm::scripting
