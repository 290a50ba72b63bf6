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
// part. Either way lambda_max(M^-1 K(D)) <= lambda_max of that undamaged operator.
//  - T <= 0 (plane stress nu <= 1/3, plane strain and 3D nu <= 1/4: the materials of all
//    four benchmarks): 2 / sqrt(local_stiffness_bound), a bound proved in §6, the infinite
//    lattice's lambda_max and above that of every finite body; one pass over C's rows.
//  - T > 0: the Lanczos estimate damage_proof_dt_lanczos.
// Tension-only damage is covered too (its secant stiffness has the same form).
// With a halo (a part of a distributed body, halo.hpp) the bound is the maximum over the
// processes (the same number as the serial one) and the Lanczos iteration runs on the whole
// body: the same start vector, ghosts updated before each product, dot products summed over
// processes; its limit then differs from the serial one at round-off.
double damage_proof_dt(const Operators& ops, const Halo* halo = nullptr);
// lambda_max(M^-1 2 B^T diag(k) B) <= max over particles I of the largest Gershgorin row sum
// of A_I / m, A_I = sum over I's bonds of k_b n_b n_b^T (docs/theory.md §6: from
// (n.(x_i - x_j))^2 <= 2 (n.x_i)^2 + 2 (n.x_j)^2; on this lattice the row sums are largest at
// a particle with all its bonds, where A_I is diagonal and the bound is the infinite
// lattice's lambda_max). Needs the direction codes (has_directions).
double local_stiffness_bound(const Operators& ops, const Halo* halo = nullptr);
double damage_proof_dt_bound(const Operators& ops, const Halo* halo = nullptr);
// 2 / sqrt of the Lanczos estimate of lambda_max of the undamaged operator above (K(0) for
// T > 0, its local part for T < 0): by default 24 steps extrapolated in k
// (largest_eigenvalue_extrapolated), for 24 x 4 sparse products. On the bodies of
// test_spectral.cpp it is at most 2.7e-3 below lambda (40 plain steps: 2.5e-3 on the same
// body), ~2e-4 on a large plate where 40 plain steps leave 1e-3, and up to 1e-3 above it on
// small bodies: 1.4e-3 in dt at worst, inside the default's 0.95 fraction.
inline constexpr int kDamageProofSteps = 24;
double damage_proof_dt_lanczos(const Operators& ops, int iterations = kDamageProofSteps,
                               const Halo* halo = nullptr, bool extrapolate = true);
// Largest eigenvalue of the symmetric operator apply (y = A x), n unknowns, by plain Lanczos
// (three vectors, no reorthogonalisation) from a seeded random start. With a halo, n is the
// part's local unknowns (width per particle), x's ghosts are current when apply is called,
// and the start vector is the whole body's, entry by global index.
double largest_eigenvalue(const std::function<void(const Vec&, Vec&)>& apply, Index n,
                          int iterations = 80, std::uint64_t seed = 12345,
                          const Halo* halo = nullptr);
// The same iteration (iterations a multiple of 4, >= 8), its largest Ritz values t1, t2, t3
// after iterations/4, /2 and all steps extrapolated in k. On the dense top of a lattice's
// spectrum the Ritz value's error falls as 1/k^2 (test_spectral.cpp), so it is t3 + d2/3,
// d2 = t3 - t2; where it converges faster (a small body's discrete spectrum, increments
// shrinking by r = (t2 - t1)/d2 > 4 per doubling) it is t3 + d2/(r - 1). Ritz values rise
// towards lambda_max, so the correction is >= 0 and lands on the conservative side when it
// overshoots. Where the Ritz values converge slower than 1/k^2 (r < 4) the 1/k^2 correction
// is kept, which leaves part of the error (the unsafe side, as plain steps do). An iteration
// that ends early on an invariant subspace is exact and returned as it is.
double largest_eigenvalue_extrapolated(const std::function<void(const Vec&, Vec&)>& apply, Index n,
                                       int iterations = 24, std::uint64_t seed = 12345,
                                       const Halo* halo = nullptr);

}  // namespace lpm
