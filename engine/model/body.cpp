#include "engine/model/body.hpp"

#include <cmath>

namespace lpm {

Body::Body(Lattice lattice, Material material, Model model, double thickness)
    : lattice_(std::move(lattice)), material_(material), model_(model), thickness_(thickness) {
  LPM_REQUIRE(lattice_.dim() == dimension(model_), "model ", to_string(model_), " needs a ",
              dimension(model_), "D lattice (", dimension(model_) == 2 ? "square" : "cubic",
              "), got a ", lattice_.dim(), "D one");
  validate(material_, model_);
  if (dim() == 2) {
    LPM_REQUIRE(std::isfinite(thickness) && thickness > 0, "thickness = ", thickness,
                " must be > 0");
  } else {
    thickness_ = lattice_.spacing();  // a 3D particle's depth is Dp
  }
  LPM_REQUIRE(lattice_.count() > 0, "the body has no particles");
}

double Body::particle_volume() const {
  const double a = spacing();
  return dim() == 2 ? a * a * thickness_ : a * a * a;
}

double Body::particle_area() const {
  const double a = spacing();
  return dim() == 2 ? a * thickness_ : a * a;
}

void Body::check_set_and_axis(SetId set, int axis) const {
  lattice_.set(set);  // throws for an unknown set
  LPM_REQUIRE(axis >= 0 && axis < dim(), "axis ", axis, " does not exist in a ", dim(),
              "D body");
}

void Body::velocity_bc(SetId set, int axis, TimeFunction velocity) {
  check_set_and_axis(set, axis);
  velocity_bcs_.push_back({set, axis, std::move(velocity)});
}

void Body::no_damage(SetId set) {
  lattice_.set(set);  // throws for an unknown set
  no_damage_sets_.push_back(set);
}

void Body::traction_bc(SetId set, int axis, TimeFunction traction) {
  check_set_and_axis(set, axis);
  traction_bcs_.push_back({set, axis, std::move(traction)});
}

}  // namespace lpm
