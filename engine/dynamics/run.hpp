// The run driver: advances a simulation to a step count or a time straight from one event to
// the next (an observer's sample, a step callback, a checkpoint), in chunks a monitor may
// bound, so that nothing runs per step that nobody asked for. The Lua API's sim:step and
// sim:run are a thin adapter over it (scripting/simulation_bindings.cpp); a C++ user runs a
// case with output and checkpoints through it (tests/downstream).
#pragma once
#include <functional>
#include <memory>
#include <vector>

#include "engine/dynamics/simulation.hpp"

namespace lpm {

// Something sampled between steps: a run file's series rows and field frames.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  // At the top of every chunk, before the run's end is checked (e.g. a run file's first row).
  virtual void prepare(Simulation&) {}
  // Steps from now until it next needs the state (>= 1).
  virtual Index steps_to_next(const Simulation& sim) const = 0;
  // After a chunk: whatever is due at this step.
  virtual void after_steps(Simulation& sim) = 0;
  // At the end of an advance to a time t_end (not of a step count), unless t_end lay behind
  // the step the advance started from (a restarted script replaying its runs): a last row.
  virtual void at_end(Simulation&) {}
};

// Between the chunks: the limit of a chunk's steps, a look at interrupts (which may throw),
// the progress line.
class RunMonitor {
 public:
  virtual ~RunMonitor() = default;
  virtual void begin(const Simulation&, Index /*steps*/, double /*t_end*/) {}
  virtual Index chunk() const { return Index(1) << 62; }
  virtual void check(const Simulation&) {}  // before each chunk; may throw to end the run
  virtual void stepping() {}                // before a chunk that takes steps
  virtual void update(const Simulation&) {}
  virtual void finish() {}
};

class Run {
 public:
  explicit Run(Simulation& sim) : sim_(sim) {}
  Simulation& simulation() { return sim_; }

  // fn(sim) after every `every` steps (every >= 1), after the observers' samples of that step;
  // fn may add callbacks and call stop(). In the order added.
  void on_step(Index every, std::function<void(Simulation&)> fn);
  // Observers and the monitor are not owned; they must outlive the advances that use them.
  void add_observer(RunObserver* observer) { observers_.push_back(observer); }
  void remove_observer(RunObserver* observer);
  void set_monitor(RunMonitor* monitor) { monitor_ = monitor; }
  // write(sim) after every `every` steps (0: none), after the callbacks of that step, so
  // that a run continued from it goes on with the next step as the uninterrupted one does.
  void set_checkpoints(Index every, std::function<void(Simulation&)> write);
  Index checkpoint_every() const { return checkpoint_every_; }

  // Advances `steps` steps (t_end: the time they reach, NaN for a step count), or until
  // stop(). Refused from inside an advance (a callback's). Small bodies step on one thread
  // unless a count was chosen (StepThreads, docs/threads.md).
  void advance(Index steps, double t_end);
  void advance_to(double t_end) { advance(sim_.steps_until(t_end), t_end); }
  void stop() { stop_ = true; }
  bool busy() const { return busy_; }

 private:
  struct Hook {
    Index every;
    std::function<void(Simulation&)> fn;
  };
  Simulation& sim_;
  std::vector<Hook> hooks_;
  std::vector<RunObserver*> observers_;
  RunMonitor* monitor_ = nullptr;
  Index checkpoint_every_ = 0;
  std::function<void(Simulation&)> write_checkpoint_;
  bool busy_ = false, stop_ = false;
};

}  // namespace lpm
