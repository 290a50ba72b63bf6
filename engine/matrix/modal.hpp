// Modal analysis of the model in matrix form (stiffness.hpp): the lowest eigenpairs of
// K phi = lambda M phi (lambda = omega^2; a free body has 3 (2D) or 6 (3D) zero modes, the
// linearised rigid motions), and the smallest eigenvalue of K(D) away from the rigid-body
// null space, to check positive semidefiniteness as damage grows.
//
// Method: a dense symmetric eigensolver up to ModalOptions::dense_limit unknowns (exact to
// round-off); beyond, shift-invert Lanczos with full reorthogonalisation, the shifted matrix
// K + sigma M (K + sigma I for the stiffness check) factorised once by CHOLMOD. Shift-invert
// maps the lowest lambda to the largest, well separated mu = 1/(lambda + sigma), so Lanczos
// converges in a few times `count` steps where plain Lanczos on K would need thousands.
// Memory: the Lanczos basis, dofs x (number of steps) doubles.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "engine/core/types.hpp"

namespace lpm {

struct ModalOptions {
  // sigma [1/s^2]; <= 0: automatic, 1e-6 x the mean of diag(K) / diag(M) (the scale of the
  // spectrum), small enough to separate the rigid modes and far above round-off.
  double shift = 0.0;
  int block_size = 6;        // vectors per Lanczos block: >= the largest multiplicity wanted
  int max_steps = 0;         // basis vectors; 0: automatic, min(free dofs, max(10 count, 120))
  double tolerance = 1e-10;  // relative residual |A y - mu y| / mu of a converged Ritz pair
  Index dense_limit = 1500;  // dofs up to which the dense solver is used
  std::uint64_t seed = 12345;
};

struct Modes {
  Vec values;               // lambda = omega^2 [1/s^2], ascending (Rayleigh quotients)
  Eigen::MatrixXd vectors;  // dofs x count, M-orthonormal: phi^T M phi = 1
  // |K phi - lambda M phi| / (d_max |M phi|), d_max = max diag(K)/diag(M): round-off for an
  // exact eigenpair, whatever the units.
  Vec residuals;
  std::string method;  // "dense" or "shift-invert Lanczos (CHOLMOD)"
  int steps = 0;       // Lanczos steps taken (0 for dense)
};

// The `count` lowest eigenpairs of K phi = lambda M phi, M = diag(mass).
Modes lowest_modes(const SpMat& K, const Vec& mass, int count, const ModalOptions& options = {});

// Number of eigenvalues below rel_tol x lambda_max in a set of modes: the rigid-body (and
// mechanism) count. rel_tol 1e-9 sits between round-off of a zero eigenvalue (~1e-14
// lambda_max) and the lowest elastic mode of any lattice up to ~10^8 particles
// (~lambda_max / n_side^2).
int count_zero_modes(const Modes& modes, double lambda_max, double rel_tol = 1e-9);

// The smallest eigenvalue of K itself (units of K, N/m) on the orthogonal complement of the
// rigid-body modes R (dofs x r, orthonormal columns, e.g. rigid_body_modes()). Every rigid
// motion has zero elongation (B R = 0 exactly), so span(R) is in the null space of K(D) for
// every damage field and its complement is invariant: this is the spectrum of K with the
// rigid-body null space removed. smallest >= 0 (to round-off) <=> K is PSD; smallest ~ 0
// means a further zero mode (a mechanism: a loose particle or piece).
struct StiffnessCheck {
  double smallest = 0.0;  // smallest eigenvalue on the complement [N/m]
  double largest = 0.0;   // largest eigenvalue of K [N/m], the scale for `smallest`
  int removed = 0;        // rigid-body modes projected out (R.cols())
  std::string method;     // "dense" or "shift-invert Lanczos (CHOLMOD), shift ..."
  // smallest >= -rel_tol x largest; rel_tol 1e-12 is ~100 x the round-off of a dense solve.
  bool positive_semidefinite(double rel_tol = 1e-12) const {
    return smallest >= -rel_tol * largest;
  }
};
StiffnessCheck smallest_stiffness_eigenvalue(const SpMat& K, const Eigen::MatrixXd& R,
                                             const ModalOptions& options = {});

}  // namespace lpm
