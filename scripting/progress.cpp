#include "scripting/progress.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace lpm::scripting {

namespace {
std::string clock_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}
}  // namespace

Progress::Progress(bool enabled, Index particles, Index first_step, Index total_steps, double t_end)
    : enabled_(enabled),
      particles_(particles),
      first_step_(first_step),
      total_steps_(total_steps),
      t_end_(t_end),
      start_(Clock::now()),
      last_draw_(start_),
      last_step_(first_step) {}

void Progress::update(Index step, double time) {
  const auto now = Clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const Index done = step - first_step_;
  // About 0.1 s of steps per chunk, grown at most tenfold at a time so that a slow first
  // step (caches, page faults) does not make the first estimate too large.
  if (done > 0 && elapsed > 0) {
    const double rate = static_cast<double>(done) / elapsed;
    chunk_ = std::clamp<Index>(static_cast<Index>(0.1 * rate), 1, std::max<Index>(10 * chunk_, 10));
  }
  last_step_ = step;
  last_time_ = time;
  if (enabled_ && std::chrono::duration<double>(now - last_draw_).count() >= 0.5) {
    draw(step, time, false);
    last_draw_ = now;
  }
}

void Progress::draw(Index step, double time, bool final) {
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const Index done = step - first_step_;
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  char head[96];
  if (std::isfinite(t_end_))
    std::snprintf(head, sizeof head, "t = %.4e / %.4e s", time, t_end_);
  else
    std::snprintf(head, sizeof head, "t = %.4e s", time);
  std::string tail;
  if (final) {
    tail = "  done in " + clock_text(elapsed);
  } else {
    const double left = rate > 0 ? static_cast<double>(total_steps_ - done) / rate : NAN;
    tail = "  left " + clock_text(left);
  }
  std::fprintf(stderr, "\r%s  step %ld  %ld particles  %.0f steps/s%s\033[K", head,
               static_cast<long>(step), static_cast<long>(particles_), rate, tail.c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  // Short runs leave no line; a long one leaves its final state.
  if (drawn_) {
    draw(last_step_, last_time_, true);
    std::fputc('\n', stderr);
    std::fflush(stderr);
  }
}

}  // namespace lpm::scripting
