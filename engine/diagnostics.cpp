#include "engine/diagnostics.hpp"

#include <cmath>

namespace lpm {

CrackTracker::CrackTracker(std::string name, std::array<double, 3> origin,
                           std::vector<Index> region, double threshold)
    : name_(std::move(name)),
      origin_(origin),
      tip_(origin),
      region_(std::move(region)),
      threshold_(threshold) {}

void CrackTracker::update(const Vec& X, int dim, const Arr& D) {
  // Fig. 3: the farthest fully damaged particle from the origin. Damage never decreases,
  // so this distance never decreases either and the tip only moves when it grows.
  double best = distance_ * distance_;
  Index best_p = -1;
  for (Index p : region_) {
    if (D[p] < threshold_) continue;
    double d2 = 0;
    for (int a = 0; a < dim; ++a) {
      const double d = X[p * dim + a] - origin_[a];
      d2 += d * d;
    }
    if (d2 > best) {
      best = d2;
      best_p = p;
    }
  }
  if (best_p < 0) return;
  double step = 0;  // Eq. 11/12: |r_{n+1} - r_n|
  for (int a = 0; a < dim; ++a) {
    const double d = X[best_p * dim + a] - tip_[a];
    step += d * d;
    tip_[a] = X[best_p * dim + a];
  }
  length_ += std::sqrt(step);
  distance_ = std::sqrt(best);
  if (!initiated_) {
    initiated_ = true;
    initiation_time_ = time_;
  }
}

double CrackTracker::sample_speed(double time) {
  const double dt = time - window_start_time_;
  const double speed = dt > 0 ? (length_ - window_start_length_) / dt : 0.0;  // Eq. 11
  window_start_time_ = time;
  window_start_length_ = length_;
  return speed;
}

}  // namespace lpm
