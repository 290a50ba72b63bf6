// Boundary conditions on particle sets: prescribed velocity components (a constant or a
// function of time such as the ramp of Eq. 19), fixed components, and tractions. Each
// function is sampled once per step per condition, never per particle.
#pragma once
#include <functional>
#include <string>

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

}  // namespace lpm
