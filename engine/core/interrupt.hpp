// A request to stop, for the engine's long loops (the band cell's calibration, Lanczos, the
// quasi-static iterations): set from a signal handler (the scripting layer's SIGINT) or any
// thread, polled where a loop can stop cleanly. The engine knows nothing of signals or Lua.
#pragma once
#include "engine/core/types.hpp"

namespace lpm {

// Async-signal-safe (a lock-free atomic) and visible to every thread.
void set_interrupt_requested(bool on);
bool interrupt_requested();

// What a loop throws when it sees the request; the request stays set, so that every loop
// running at the time (e.g. the calibration on its own thread) stops too. Who catches it
// (the scripting layer) clears it.
class Interrupted : public Error {
 public:
  using Error::Error;
};

// Throws Interrupted("interrupted during <what>") when a stop is requested: one relaxed
// atomic load otherwise.
void check_interrupt(const char* what);

}  // namespace lpm
