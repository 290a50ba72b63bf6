// What a run reports: energies, momentum, crack tips (Eqs. 11-12) and reactions.
#pragma once
#include "engine/core/halo.hpp"
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "engine/model/lattice.hpp"

namespace lpm {

struct Energies {
  double kinetic = 0.0;
  double strain = 0.0;         // 1/2 u^T K(D) u
  double external_work = 0.0;  // by tractions and prescribed velocities, since t = 0
  double potential = 0.0;      // of the force terms that hold energy (ForceTerm::energy)
  double contact = 0.0;        // contact's part of it (engine/dynamics/contact.hpp)
  // The energy balance: what the boundaries put in and the body no longer holds as kinetic,
  // elastic or a force term's energy. With the secant damage of Eq. 3 (unloading to the
  // origin) that is the energy damage dissipated, all of it (process zones with D < 0.95
  // too), plus the bounded energy error of the scheme (docs/stability.md).
  double dissipated_balance() const { return external_work - kinetic - strain - potential; }
};

// Defaults of Simulation::add_crack_tracker (and sim:crack_tracker): s = 5 Dp bounds the
// band's bias at 7.7% for w = 2 Dp (see CrackTracker); 2 µs holds 4 Dp of growth at
// 1000 m/s for the paper's Dp = 0.5 mm.
constexpr double kDefaultPathSpacing = 5.0;   // in units of Dp
constexpr double kDefaultSpeedWindow = 2e-6;  // [s]
constexpr double kMinDefaultWindowSteps = 10;  // the default window spans at least 10 steps
// The most steps a speed window spans: its samples are allocated up front and the fit runs
// over them every step.
constexpr double kMaxWindowSteps = 1e5;

struct CrackTrackerOptions {
  double threshold = 0.95;  // "fully damaged" (Fig. 3)
  // s of the resampled path [m]: a vertex is kept when the tip is s farther from the origin
  // than the last vertex. 0 keeps every tip position: the path is then the Eq. 12 path.
  double path_spacing = 0.0;
  double speed_window = 2e-6;  // [s] of the least-squares fit of speed()
  double dt = 0.0;             // time between updates [s] (> 0): sizes the fit's buffer
  // Causality bound of the resampled path [m/s] (Simulation: the longitudinal wave speed
  // c_l). A tip move longer than max_speed x (time since the last update) + path_spacing
  // is no growth of this crack (a crack tip cannot outrun c_l): damage ahead of it, or a
  // second crack, became the farthest. path_length() then restarts from the new tip
  // without the jump (jumps() counts them). Infinite, or path_spacing = 0: no bound.
  double max_speed = std::numeric_limits<double>::infinity();
  // 3D: distances, the path and its speed in the x-y plane only, for a crack through the
  // thickness of a plate: the tip is the front's farthest point in the plane, and the
  // front's leading layer changing adds no length (no effect in 2D).
  bool in_plane = false;
};

// The farthest fully damaged particle (D >= threshold) from an origin within a region
// (Fig. 3). The tip starts at the origin. Three measures follow it:
//
// - length(): the paper's path, Σ|r_{n+1} - r_n| over every tip move (Eq. 12: dissipated
//   energy = G_f * length per unit depth). On a band a few particles wide the farthest
//   particle hops sideways inside the band, and every hop adds up to the band width w.
// - path_length(): the same forward path resampled. A vertex is kept only when the tip is
//   at least s = path_spacing farther from the origin than the last vertex (the tracker's
//   own forward coordinate, which never decreases), and the length is the polyline through
//   the vertices plus the partial segment from the last vertex to the tip. Two vertices
//   inside a band of width w, s apart along it, add at most sqrt(s^2 + w^2) - s over the
//   true advance s: a relative bias <= sqrt(1 + (w/s)^2) - 1 (w = 2 Dp, s = 5 Dp: 7.7%;
//   the jittered bands of the tests stay within 2.2 Dp over 60 Dp), plus <= w once for the
//   partial segment, however long the crack. A crack that curves with radius R loses s^2 / (24 R^2) relative (chords).
//   Chosen over a skeleton of the D >= 0.95 set because it needs no connectivity pass or
//   storage beyond two points, works the same in 2D and 3D, and keeps the paper's notion
//   of the crack as the path of its tip; path_spacing = 0 gives Eq. 12 exactly.
// - speed(): the least-squares slope of path_length() against time over the last
//   speed_window seconds (one sample per update). Over one step the tip moves 0 or >= Dp,
//   so a difference quotient (Eq. 11) is quantised in steps of Dp/dt; a fit over a window
//   of n steps has the error of the length (a few Dp) spread over the window: |error| <=
//   E sum|t_i - t̄| / sum (t_i - t̄)^2 ~ 3 E / window for a length error within ±E. A jump
//   H of the tip (to damage far ahead, not growth) reads as up to 1.5 H / window.
//   With max_speed (the causality bound in CrackTrackerOptions) such a jump adds nothing:
//   the path continues from the new tip, so neither the length nor the speed sees it.
//   Samples start at initiation (the jump from the origin to the first fully damaged
//   particle is where the crack starts, not growth), and the speed is 0 until the crack is
//   one window old.
//
// update() allocates nothing: the fit's samples live in a ring buffer sized at
// construction (speed_window / dt + 1 samples).
class CrackTracker {
 public:
  CrackTracker(std::string name, std::array<double, 3> origin, std::vector<Index> region,
               const CrackTrackerOptions& options);

  // Called once per step with the reference positions and damage, after set_time.
  // With a halo (a distributed run; the region holds this process's owned particles) the
  // farthest particle is the farthest over processes, the lowest global index among ties,
  // which is the serial choice; every process then holds the same tracker.
  void update(const Vec& X, int dim, const Arr& D, const Halo* halo = nullptr);
  // The same when only the particles in changed[0, count) can have reached the threshold
  // since the last update (the damage phase's list of particles whose D changed): damage
  // never decreases, so every other particle was looked at when it reached it, and the tip
  // is the one update() would find, ties included, while the region is in increasing index
  // order (as point sets are). A tracker looks at its whole region on its first update and
  // after rescan() (damage set or restored by other means); so does a region out of order.
  void update(const Vec& X, int dim, const Arr& D, const Index* changed, Index count, const Halo* halo);
  void rescan() { rescan_ = true; }
  // Speed over the window since the previous sample (Eq. 11), then starts a new window.
  double sample_speed(double time);

  const std::string& name() const { return name_; }
  const std::array<double, 3>& tip() const { return tip_; }
  double length() const { return length_; }            // Eq. 12 path [m]
  double path_length() const { return path_length_; }  // resampled path [m]
  double speed() const { return speed_; }              // fitted [m/s]
  double max_speed() const { return max_speed_; }      // largest speed() so far [m/s]
  double distance() const { return distance_; }        // |tip - origin|
  int jumps() const { return jumps_; }                 // moves beyond the causality bound
  bool initiated() const { return initiated_; }
  double initiation_time() const { return initiation_time_; }
  double path_spacing() const { return options_.path_spacing; }
  double speed_window() const { return options_.speed_window; }
  void set_time(double t) { time_ = t; }

  // The tracker's whole evolving state as numbers (checkpoint.hpp): tip, path, speed
  // window, sample ring buffer. load() takes what save() gave for a tracker of the same
  // name, region and options; it throws lpm::Error on a size mismatch.
  std::vector<double> save() const;
  void load(const std::vector<double>& state);
  // The region's particle indices and the options: what a checkpoint's fingerprint covers.
  const std::vector<Index>& region() const { return region_; }
  const CrackTrackerOptions& options() const { return options_; }
  const std::array<double, 3>& origin() const { return origin_; }

 private:
  void add_sample();
  double fitted_slope() const;
  // The farthest particle beyond distance_ among candidates (p is one), then the tip's move.
  void consider(const Vec& X, int dim, Index p, double& best, Index& best_p) const;
  // Distances in the x-y plane (in_plane, 3D). Each distance keeps its own loop over dim
  // otherwise, the expressions and their order of before the option: the choice among
  // equally far particles rests on their last bit.
  bool in_plane(int dim) const { return options_.in_plane && dim == 3; }
  void move_tip(const Vec& X, int dim, double best, Index best_p, const Halo* halo);

  std::string name_;
  std::array<double, 3> origin_, tip_, vertex_;
  std::vector<Index> region_;
  std::vector<unsigned char> in_region_;  // by particle index, when the region is ordered
  bool rescan_ = true;
  CrackTrackerOptions options_;
  double distance_ = 0.0, length_ = 0.0;
  double vertex_distance_ = 0.0, polyline_ = 0.0, path_length_ = 0.0;
  double speed_ = 0.0, max_speed_ = 0.0;
  double window_start_time_ = 0.0, window_start_length_ = 0.0;
  bool initiated_ = false;
  double initiation_time_ = std::numeric_limits<double>::quiet_NaN();
  double time_ = 0.0, last_update_time_ = 0.0;
  int jumps_ = 0;
  // Ring buffer of (time, path_length) since initiation: the newest `count_` samples end at
  // `head_` - 1 (mod capacity).
  std::vector<double> sample_t_, sample_l_;
  std::size_t head_ = 0, count_ = 0;
};

}  // namespace lpm
