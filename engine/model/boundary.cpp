#include "engine/model/boundary.hpp"

namespace lpm {

TimeFunction ramp(double v0, double t0) {
  LPM_REQUIRE(t0 > 0, "ramp time t0 = ", t0, " must be > 0");
  return TimeFunction([v0, t0](double t) { return t < t0 ? v0 * t / t0 : v0; });  // Eq. 19
}

int axis_from_string(const std::string& axis, int dim) {
  const int a = axis == "x" ? 0 : axis == "y" ? 1 : axis == "z" ? 2 : -1;
  LPM_REQUIRE(a >= 0 && a < dim, "axis '", axis, "' ", a < 0 ? "is not an axis" : "does not exist",
              " in a ", dim, "D body (", dim == 2 ? "x or y" : "x, y or z", ")");
  return a;
}

}  // namespace lpm
