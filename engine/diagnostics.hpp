// What a run reports: energies, momentum, crack tips (Eqs. 11-12) and reactions.
#pragma once
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "engine/lattice.hpp"

namespace lpm {

struct Energies {
  double kinetic = 0.0;
  double strain = 0.0;         // 1/2 u^T K(D) u
  double external_work = 0.0;  // by tractions and prescribed velocities, since t = 0
};

// The farthest fully damaged particle (D >= threshold) from an origin within a region
// (Fig. 3). The tip starts at the origin. Its path length accumulates |r_{n+1} - r_n| every
// step (Eq. 12: dissipated energy = G_f * length per unit depth); the speed of Eq. 11 is
// reported over the window between two samples, since over one step it is 0 or >= Dp/dt.
class CrackTracker {
 public:
  CrackTracker(std::string name, std::array<double, 3> origin, std::vector<Index> region,
               double threshold = 0.95);

  // Called once per step with the reference positions and damage.
  void update(const Vec& X, int dim, const Arr& D);
  // Speed over the window since the previous sample (Eq. 11), then starts a new window.
  double sample_speed(double time);

  const std::string& name() const { return name_; }
  const std::array<double, 3>& tip() const { return tip_; }
  double length() const { return length_; }
  double distance() const { return distance_; }  // |tip - origin|
  bool initiated() const { return initiated_; }
  double initiation_time() const { return initiation_time_; }
  void set_time(double t) { time_ = t; }

 private:
  std::string name_;
  std::array<double, 3> origin_, tip_;
  std::vector<Index> region_;
  double threshold_;
  double distance_ = 0.0, length_ = 0.0;
  double window_start_time_ = 0.0, window_start_length_ = 0.0;
  bool initiated_ = false;
  double initiation_time_ = std::numeric_limits<double>::quiet_NaN();
  double time_ = 0.0;
};

}  // namespace lpm
