// Particle stress of Eq. 18, its principal values and the Rankine equivalent stress.
// Fields are component-major: component c of particle I at c * N + I.
#pragma once
#include "engine/operators.hpp"

namespace lpm {

// sigma0 = P f0 (Eq. 18 with the boundary correction built into P).
void particle_stress(const Operators& ops, const Vec& f0, Vec& sigma);
// Largest principal value per particle: 2D closed form, 3D trigonometric eigenvalues.
void max_principal(const Vec& sigma, int dim, Index particles, Eigen::Ref<Arr> sigma1);
// Component-major -> particle-major Voigt, multiplied by (1 - D) (Eq. 4) when D is given.
Vec to_voigt_rows(const Vec& sigma, int voigt, Index particles, const Arr* D = nullptr);

}  // namespace lpm
