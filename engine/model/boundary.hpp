// Boundary conditions on particle sets: prescribed velocity components (a constant or a
// function of time such as the ramp of Eq. 19), fixed components, and tractions. Each
// function is sampled once per step per condition, never per particle.
#pragma once
#include <functional>
#include <string>

#include "engine/core/halo.hpp"
#include "engine/model/lattice.hpp"

namespace lpm {

// A value in time: a constant, or a function sampled once per step. The function may
// throw (a Lua callback that failed); the exception leaves the step unchanged in meaning
// and propagates to the caller of Simulation::step.
class TimeFunction {
 public:
  TimeFunction(double constant = 0.0) : constant_(constant) {}  // NOLINT: implicit by design
  explicit TimeFunction(std::function<double(double)> fn) : fn_(std::move(fn)) {}
  double operator()(double t) const { return fn_ ? fn_(t) : constant_; }
  bool is_constant() const { return !fn_; }
  bool is_zero() const { return !fn_ && constant_ == 0.0; }

 private:
  double constant_ = 0.0;
  std::function<double(double)> fn_;
};

// Eq. 19: v(t) = v0 t / t0 for t < t0, v0 after.
TimeFunction ramp(double v0, double t0);

// axis: 0, 1 or 2 (x, y, z); throws lpm::Error if the axis is not one of the body's.
int axis_from_string(const std::string& axis, int dim);

struct VelocityBC {
  SetId set;
  int axis;
  TimeFunction velocity;  // fixed components are velocity 0
};

struct TractionBC {
  SetId set;
  int axis;
  TimeFunction traction;  // [Pa]; force per particle = traction * Dp * t (2D), * Dp^2 (3D)
};

// A condition flattened to the dofs it prescribes, with the scratch of the step that applies
// it (engine/dynamics/simulation.cpp: boundary_values, velocity_bcs, boundary_work).
struct DofGroup {
  std::vector<Index> dofs;
  TimeFunction value;
  double current = 0.0;                  // value for this step: v(t_{m+1}) or traction(t_{m+1/2})
  std::vector<double> u_before, v_free;  // per dof scratch for the work of this step
  bool does_work = true;
  int bc = -1;         // index of the body's condition it comes from
  double force = 0.0;  // constraint force during the last step (velocity groups)
};

// The velocity conditions as dof groups, in order: a later condition overrides an earlier
// one on the same dof. The tractions as dof groups: they add up. A group with no dof left in
// the whole body is dropped (halo: a part's count is summed over the processes, so that a
// part keeps a group it has no dofs of and every process runs the serial run's phases).
// Collective with a halo.
std::vector<DofGroup> velocity_dof_groups(const Lattice& lattice,
                                          const std::vector<VelocityBC>& bcs, int dim,
                                          const Halo* halo);
std::vector<DofGroup> traction_dof_groups(const Lattice& lattice,
                                          const std::vector<TractionBC>& bcs, int dim,
                                          const Halo* halo);

}  // namespace lpm
