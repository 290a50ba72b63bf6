#include "engine/dynamics/diagnostics.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

#include "engine/core/types.hpp"

namespace lpm {

namespace {

// Samples a window of `window` seconds holds at one sample every dt, with room for
// round-off in window / dt.
std::size_t window_capacity(double window, double dt) {
  return static_cast<std::size_t>(std::floor(window / dt * (1.0 + 1e-9))) + 1;
}

}  // namespace

CrackTracker::CrackTracker(std::string name, std::array<double, 3> origin,
                           std::vector<Index> region, const CrackTrackerOptions& options)
    : name_(std::move(name)),
      origin_(origin),
      tip_(origin),
      vertex_(origin),
      region_(std::move(region)),
      options_(options) {
  LPM_REQUIRE(std::isfinite(origin[0]) && std::isfinite(origin[1]) && std::isfinite(origin[2]),
              "crack tracker '", name_, "': origin (", origin[0], ", ", origin[1], ", ", origin[2],
              ") must be finite");
  LPM_REQUIRE(options.threshold > 0.0 && options.threshold <= 1.0,
              "crack tracker threshold must lie in (0, 1], got ", options.threshold);
  LPM_REQUIRE(std::isfinite(options.path_spacing) && options.path_spacing >= 0.0,
              "crack tracker path_spacing must be >= 0, got ", options.path_spacing);
  LPM_REQUIRE(options.max_speed > 0.0, "crack tracker max_speed must be > 0, got ", options.max_speed);
  LPM_REQUIRE(std::isfinite(options.dt) && options.dt > 0.0,
              "crack tracker time step must be > 0, got ", options.dt);
  LPM_REQUIRE(std::isfinite(options.speed_window) && options.speed_window >= options.dt,
              "crack tracker speed_window must be at least one time step (", options.dt,
              " s), got ", options.speed_window);
  LPM_REQUIRE(options.speed_window / options.dt <= kMaxWindowSteps, "crack tracker speed_window ",
              options.speed_window, " s spans ", options.speed_window / options.dt,
              " steps of dt = ", options.dt, " s; at most ", kMaxWindowSteps);
  const std::size_t n = window_capacity(options.speed_window, options.dt);
  sample_t_.assign(n, 0.0);
  sample_l_.assign(n, 0.0);
  // Strictly increasing (no neighbours a >= b): the changed lists meet it in its order.
  if (!region_.empty() && region_.front() >= 0 &&
      std::adjacent_find(region_.begin(), region_.end(), std::greater_equal<>()) == region_.end()) {
    in_region_.assign(static_cast<std::size_t>(region_.back()) + 1, 0);
    for (Index p : region_) in_region_[p] = 1;
  }
}

void CrackTracker::consider(const Vec& X, int dim, Index p, double& best, Index& best_p) const {
  double d2 = 0;
  if (in_plane(dim)) {
    for (int a = 0; a < 2; ++a) {
      const double d = X[p * dim + a] - origin_[a];
      d2 += d * d;
    }
  } else {
    for (int a = 0; a < dim; ++a) {
      const double d = X[p * dim + a] - origin_[a];
      d2 += d * d;
    }
  }
  if (d2 > best) {
    best = d2;
    best_p = p;
  }
}

void CrackTracker::update(const Vec& X, int dim, const Arr& D, const Halo* halo) {
  // Fig. 3: the farthest fully damaged particle from the origin. Damage never decreases,
  // so this distance never decreases either and the tip only moves when it grows.
  double best = distance_ * distance_;
  Index best_p = -1;
  for (Index p : region_)
    if (D[p] >= options_.threshold) consider(X, dim, p, best, best_p);
  rescan_ = false;
  move_tip(X, dim, best, best_p, halo);
}

void CrackTracker::update(const Vec& X, int dim, const Arr& D, const Index* changed, Index count,
                          const Halo* halo) {
  if (rescan_ || in_region_.empty()) {
    update(X, dim, D, halo);
    return;
  }
  // changed lists a process's owned particles in increasing order (then its ghosts, never
  // in a region): the region's order, so the first of equally far particles wins, as there.
  double best = distance_ * distance_;
  Index best_p = -1;
  const Index n = static_cast<Index>(in_region_.size());
  for (Index c = 0; c < count; ++c) {
    const Index p = changed[c];
    if (p < n && in_region_[p] && D[p] >= options_.threshold) consider(X, dim, p, best, best_p);
  }
  move_tip(X, dim, best, best_p, halo);
}

void CrackTracker::move_tip(const Vec& X, int dim, double best, Index best_p, const Halo* halo) {
  double at[3] = {0, 0, 0};  // the new tip
  if (best_p >= 0)
    for (int a = 0; a < dim; ++a) at[a] = X[best_p * dim + a];
  if (halo) {
    Index global = best_p >= 0 ? halo->global_index(best_p) : -1;
    halo->max_location(best, global, at, dim);
    best_p = global;
  }
  const double elapsed = time_ - last_update_time_;
  last_update_time_ = time_;
  if (best_p >= 0) {
    double step = 0, grown = 0;  // Eq. 11/12: |r_{n+1} - r_n|; |old tip - last vertex|
    if (in_plane(dim)) {
      for (int a = 0; a < 2; ++a) {
        const double d = at[a] - tip_[a], g = tip_[a] - vertex_[a];
        step += d * d;
        grown += g * g;
      }
      for (int a = 0; a < dim; ++a) tip_[a] = at[a];
    } else {
      for (int a = 0; a < dim; ++a) {
        const double d = at[a] - tip_[a], g = tip_[a] - vertex_[a];
        step += d * d;
        grown += g * g;
        tip_[a] = at[a];
      }
    }
    step = std::sqrt(step);
    length_ += step;
    distance_ = std::sqrt(best);
    // The causality bound: a move no crack tip can make in `elapsed` is not growth of this
    // crack; the resampled path restarts at the new tip (CrackTrackerOptions::max_speed).
    if (initiated_ && options_.path_spacing > 0 &&
        step > options_.max_speed * elapsed + options_.path_spacing) {
      ++jumps_;
      polyline_ += std::sqrt(grown);  // the path up to the old tip stays
      vertex_ = tip_;
      vertex_distance_ = distance_;
      path_length_ = polyline_;
      add_sample();
      return;
    }
    // The resampled path: a new vertex once the tip is path_spacing farther from the
    // origin than the last one, so hops across the band between vertices add nothing.
    double to_tip = 0;
    if (in_plane(dim)) {
      for (int a = 0; a < 2; ++a) to_tip += (tip_[a] - vertex_[a]) * (tip_[a] - vertex_[a]);
    } else {
      for (int a = 0; a < dim; ++a) to_tip += (tip_[a] - vertex_[a]) * (tip_[a] - vertex_[a]);
    }
    to_tip = std::sqrt(to_tip);
    if (distance_ - vertex_distance_ >= options_.path_spacing) {
      polyline_ += to_tip;
      vertex_ = tip_;
      vertex_distance_ = distance_;
      to_tip = 0.0;
    }
    path_length_ = polyline_ + to_tip;
    if (!initiated_) {
      initiated_ = true;
      initiation_time_ = time_;
      count_ = 0;  // the fit starts here: no samples from before the crack existed
    }
  }
  if (initiated_) add_sample();
}

void CrackTracker::add_sample() {
  const std::size_t cap = sample_t_.size();
  const std::size_t newest = (head_ + cap - 1) % cap;
  if (count_ > 0 && sample_t_[newest] == time_) {
    sample_l_[newest] = path_length_;  // a second update at the same time replaces the sample
  } else {
    sample_t_[head_] = time_;
    sample_l_[head_] = path_length_;
    head_ = (head_ + 1) % cap;
    count_ = std::min(count_ + 1, cap);
  }
  // Keep the samples of [t - window, t] (round-off: a sample exactly window old stays).
  const double oldest_kept = time_ - options_.speed_window * (1.0 + 1e-9);
  while (count_ > 1 && sample_t_[(head_ + cap - count_) % cap] < oldest_kept) --count_;
  // The fit needs a crack as old as the window; until then it is 0 (see the header).
  const bool full = time_ - initiation_time_ >= options_.speed_window * (1.0 - 1e-9);
  speed_ = full ? fitted_slope() : 0.0;
  max_speed_ = std::max(max_speed_, speed_);
}

double CrackTracker::fitted_slope() const {
  // Least squares L = a + b t over the window, about the mean time (no cancellation).
  const std::size_t cap = sample_t_.size();
  const std::size_t first = (head_ + cap - count_) % cap;
  double tm = 0, lm = 0;
  for (std::size_t k = 0; k < count_; ++k) {
    const std::size_t i = (first + k) % cap;
    tm += sample_t_[i];
    lm += sample_l_[i];
  }
  tm /= static_cast<double>(count_);
  lm /= static_cast<double>(count_);
  double stt = 0, stl = 0;
  for (std::size_t k = 0; k < count_; ++k) {
    const std::size_t i = (first + k) % cap;
    stt += (sample_t_[i] - tm) * (sample_t_[i] - tm);
    stl += (sample_t_[i] - tm) * (sample_l_[i] - lm);
  }
  return stt > 0 ? stl / stt : 0.0;
}

double CrackTracker::sample_speed(double time) {
  const double dt = time - window_start_time_;
  const double speed = dt > 0 ? (length_ - window_start_length_) / dt : 0.0;  // Eq. 11
  window_start_time_ = time;
  window_start_length_ = length_;
  return speed;
}

// Layout: 16 scalars + tip (3) + vertex (3) + head, count, capacity + the two buffers.
// Indices and counts are exact in a double (< 2^53).
std::vector<double> CrackTracker::save() const {
  std::vector<double> s{distance_,          length_,     vertex_distance_,  polyline_,
                        path_length_,       speed_,      max_speed_,        window_start_time_,
                        window_start_length_, initiated_ ? 1.0 : 0.0, initiation_time_, time_,
                        last_update_time_,  double(jumps_), 0.0, 0.0};
  s.insert(s.end(), tip_.begin(), tip_.end());
  s.insert(s.end(), vertex_.begin(), vertex_.end());
  s.push_back(double(head_));
  s.push_back(double(count_));
  s.push_back(double(sample_t_.size()));
  s.insert(s.end(), sample_t_.begin(), sample_t_.end());
  s.insert(s.end(), sample_l_.begin(), sample_l_.end());
  return s;
}

void CrackTracker::load(const std::vector<double>& s) {
  rescan_ = true;
  const std::size_t n = sample_t_.size(), scalars = 16 + 6 + 3;
  LPM_REQUIRE(s.size() == scalars + 2 * n && s[scalars - 1] == double(n), "crack tracker '", name_,
              "': the saved state holds ", s.size(), " values, this tracker needs ",
              scalars + 2 * n, " (another speed_window or dt)");
  std::size_t i = 0;
  distance_ = s[i++];
  length_ = s[i++];
  vertex_distance_ = s[i++];
  polyline_ = s[i++];
  path_length_ = s[i++];
  speed_ = s[i++];
  max_speed_ = s[i++];
  window_start_time_ = s[i++];
  window_start_length_ = s[i++];
  initiated_ = s[i++] != 0.0;
  initiation_time_ = s[i++];
  time_ = s[i++];
  last_update_time_ = s[i++];
  jumps_ = static_cast<int>(s[i++]);
  i += 2;  // reserved
  for (double& x : tip_) x = s[i++];
  for (double& x : vertex_) x = s[i++];
  head_ = static_cast<std::size_t>(s[i++]);
  count_ = static_cast<std::size_t>(s[i++]);
  LPM_REQUIRE(head_ < std::max<std::size_t>(n, 1) && count_ <= n, "crack tracker '", name_,
              "': the saved state is inconsistent");
  ++i;  // capacity, checked above
  std::copy(s.begin() + i, s.begin() + i + n, sample_t_.begin());
  std::copy(s.begin() + i + n, s.begin() + i + 2 * n, sample_l_.begin());
}

}  // namespace lpm
