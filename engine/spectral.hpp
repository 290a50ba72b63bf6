// The spectral stable time step: dt_crit = 2 / omega_max, omega_max^2 the largest
// eigenvalue of M^-1 K (lpm-conventions.md: the predictor-corrector is neutral for
// omega dt <= 2 and grows beyond), by Lanczos iteration on the force operator.
#pragma once
#include <cstdint>
#include <functional>

#include "engine/types.hpp"

namespace lpm {

// Largest eigenvalue of the symmetric operator apply (y = A x), n unknowns, by plain Lanczos
// (three vectors, no reorthogonalisation) from a seeded random start.
double largest_eigenvalue(const std::function<void(const Vec&, Vec&)>& apply, Index n,
                          int iterations = 80, std::uint64_t seed = 12345);

}  // namespace lpm
