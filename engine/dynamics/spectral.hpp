// The spectral stable time step: dt_crit = 2 / omega_max, omega_max^2 the largest
// eigenvalue of M^-1 K (docs/theory.md §6: the predictor-corrector is neutral for
// omega dt <= 2 and grows beyond), by Lanczos iteration on the force operator.
#pragma once
#include <cstdint>
#include <functional>

#include "engine/core/halo.hpp"
#include "engine/core/types.hpp"

namespace lpm {

struct Operators;

// A time step stable for every damage field of the body (docs/theory.md §6). With
// K(D) = 2 B^T diag(k (1 - D_b)) B + T (C B)^T diag(1 - D) (C B) and 0 <= 1 - D <= 1, every
// term is positive semidefinite for T >= 0, so K(D) <= K(0) (Loewner order); for T < 0 the
// non-local terms are negative semidefinite and K(D) <= 2 B^T diag(k) B, the undamaged local
// part. Either way lambda_max(M^-1 K(D)) <= lambda_max of that undamaged operator, and
// 2 / sqrt of its Lanczos estimate is returned: 40 steps leave ~1e-3 in lambda, 5e-4 in dt,
// far inside the default's 0.95 fraction, for 40 x 4 sparse products at set-up.
// Tension-only damage is covered too (its secant stiffness has the same form).
// With a halo (a part of a distributed body, halo.hpp) the iteration runs on the whole body:
// the same start vector, ghosts updated before each product, dot products summed over
// processes; the limit then differs from the serial one at round-off.
double damage_proof_dt(const Operators& ops, int iterations = 40, const Halo* halo = nullptr);
// Largest eigenvalue of the symmetric operator apply (y = A x), n unknowns, by plain Lanczos
// (three vectors, no reorthogonalisation) from a seeded random start. With a halo, n is the
// part's local unknowns (width per particle), x's ghosts are current when apply is called,
// and the start vector is the whole body's, entry by global index.
double largest_eigenvalue(const std::function<void(const Vec&, Vec&)>& apply, Index n,
                          int iterations = 80, std::uint64_t seed = 12345,
                          const Halo* halo = nullptr);

}  // namespace lpm
