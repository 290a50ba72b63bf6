#include "engine/dynamics/run.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/parallel.hpp"

namespace lpm {

void Run::on_step(Index every, std::function<void(Simulation&)> fn) {
  LPM_REQUIRE(every >= 1, "step interval must be >= 1, got ", every);
  hooks_.push_back({every, std::move(fn)});
}

void Run::remove_observer(RunObserver* observer) {
  observers_.erase(std::remove(observers_.begin(), observers_.end(), observer), observers_.end());
}

void Run::set_checkpoints(Index every, std::function<void(Simulation&)> write) {
  LPM_REQUIRE(every >= 0, "checkpoint interval must be >= 0 steps, got ", every);
  LPM_REQUIRE(every == 0 || write, "checkpoints every ", every, " steps need a writer");
  checkpoint_every_ = every;
  write_checkpoint_ = std::move(write);
}

void Run::advance(Index steps, double t_end) {
  LPM_REQUIRE(!busy_,
              "the simulation is already running: Run::advance cannot be called from its own "
              "callbacks (Run::stop ends a run early)");
  LPM_REQUIRE(steps >= 0 && steps <= kMaxSteps - sim_.step_count(), "step count ", steps,
              " from step ", sim_.step_count(), " goes past the most steps a run takes, 2^53");
  struct BusyGuard {
    bool& flag;
    explicit BusyGuard(bool& f) : flag(f) { flag = true; }
    ~BusyGuard() { flag = false; }
  } busy(busy_);
  const StepThreads threads(sim_.particles(), sim_.dim());
  const Index last = sim_.step_count() + steps;
  stop_ = false;
  RunMonitor none;
  RunMonitor& monitor = monitor_ ? *monitor_ : none;
  monitor.begin(sim_, steps, t_end);
  while (!stop_) {
    for (RunObserver* o : observers_) o->prepare(sim_);
    if (sim_.step_count() >= last) break;
    monitor.check(sim_);
    Index k = std::min(last - sim_.step_count(), monitor.chunk());
    for (const auto& hook : hooks_) k = std::min(k, hook.every - sim_.step_count() % hook.every);
    for (const RunObserver* o : observers_) k = std::min(k, o->steps_to_next(sim_));
    if (checkpoint_every_ > 0)
      k = std::min(k, checkpoint_every_ - sim_.step_count() % checkpoint_every_);
    if (k > 0) monitor.stepping();
    sim_.step(k);
    for (RunObserver* o : observers_) o->after_steps(sim_);
    const Index now = sim_.step_count();
    for (std::size_t i = 0; i < hooks_.size() && !stop_; ++i) {  // callbacks may add callbacks
      if (now % hooks_[i].every != 0) continue;
      const auto fn = hooks_[i].fn;  // a copy: adding a callback may move the vector
      fn(sim_);
    }
    if (checkpoint_every_ > 0 && now % checkpoint_every_ == 0) write_checkpoint_(sim_);
    monitor.update(sim_);
  }
  monitor.finish();
  // The row at the end of the run, unless t_end lies behind the step this run started from
  // by a step or more (a restarted script replaying its runs passed the checkpoint).
  const bool behind = steps == 0 && sim_.time() - t_end >= sim_.dt() * (1.0 - 1e-6);
  if (std::isfinite(t_end) && !behind)
    for (RunObserver* o : observers_) o->at_end(sim_);
}

}  // namespace lpm
