// The progress line of a long run on stderr: simulated time, step, particles, steps/s and
// the time left, redrawn in place at most twice a second. It also sizes the chunks of steps
// the run loop takes between looks at the clock and at Ctrl-C (about 0.1 s of work each).
#pragma once
#include <chrono>
#include <cstdio>

#include "engine/core/types.hpp"

namespace lpm::scripting {

class Progress {
 public:
  // enabled: draw the line (stderr is a terminal and not --quiet). total_steps: the steps
  // this run takes; t_end: its end time (NaN for sim:step).
  Progress(bool enabled, Index particles, Index first_step, Index total_steps, double t_end);
  ~Progress() { finish(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Steps to take before coming back (>= 1).
  Index chunk() const { return chunk_; }
  // After steps: updates the rate and redraws when due.
  void update(Index step, double time);
  // Ends the line (once).
  void finish();

 private:
  using Clock = std::chrono::steady_clock;
  void draw(Index step, double time, bool final);

  bool enabled_;
  bool drawn_ = false, finished_ = false;
  Index particles_, first_step_, total_steps_;
  double t_end_;
  Clock::time_point start_, last_draw_;
  Index chunk_ = 1;
  Index last_step_ = 0;
  double last_time_ = 0.0;
};

}  // namespace lpm::scripting
