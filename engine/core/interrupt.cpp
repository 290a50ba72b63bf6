#include "engine/core/interrupt.hpp"

#include <atomic>
#include <string>

namespace lpm {

namespace {
std::atomic<int> requested{0};
static_assert(std::atomic<int>::is_always_lock_free, "a signal handler sets the request");
}  // namespace

void set_interrupt_requested(bool on) { requested.store(on ? 1 : 0, std::memory_order_relaxed); }

bool interrupt_requested() { return requested.load(std::memory_order_relaxed) != 0; }

void check_interrupt(const char* what) {
  if (interrupt_requested()) throw Interrupted(std::string("interrupted during ") + what);
}

}  // namespace lpm
