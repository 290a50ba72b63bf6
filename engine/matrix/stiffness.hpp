// The model in matrix form (docs/theory.md §3): with dl = B u, S = C dl and the bond force
// of Eq. 3, the internal force is F = 2 B^T f = -K(D) u with
//   K(D) = 2 B^T [diag(k (1 - D_b)) + (T/2) C^T diag(1 - D) C] B,   D_b = (D_I + D_J)/2,
// symmetric for every damage field, positive semidefinite in every case tried (proved for
// T >= 0; for T < 0 observed, docs/verification.md §2), and singular on the linearised
// rigid motions (3 in 2D, 6 in 3D). The mass matrix is M = rho V I (one mass per particle).
#pragma once
#include <Eigen/Core>
#include <vector>

#include "engine/model/operators.hpp"
#include "engine/core/types.hpp"

namespace lpm {

// K(D), dofs x dofs, assembled as sparse products of the operators (no per-bond loops), so
// it is the same linear map as InternalForce::compute: K(D) u = -F(u) to round-off.
// D has one value per particle in [0, 1]; an empty D means undamaged.
SpMat stiffness_matrix(const Operators& ops, const Arr& D = Arr());
// Eq. 3's tangent as the weights W of K = H^T W H, H = [B; C B]: 2 k_b (1 - D_b) per bond,
// D_b = (C^T D)_b / 2, and T (1 - D_i) per particle (D empty: undamaged).
Vec bond_weights(const Operators& ops, const Arr& D);
Vec site_weights(const Operators& ops, const Arr& D);

// The diagonal of M: rho V for every dof (particle-major, like the displacement).
Vec mass_vector(const Operators& ops);

// The frame of the rigid motions below: the centroid of X and the largest distance from it.
struct RigidFrame {
  Eigen::VectorXd centroid;
  double size = 1.0;
};
RigidFrame rigid_frame(const Vec& X, int dim);

// The linearised rigid motions for reference positions X (particle-major): 3 columns in 2D
// (translation x, y; rotation about z), 6 in 3D (translation x, y, z; rotations about x, y,
// z). Rotations are about the centroid X_c, u_I = e_k x (X_I - X_c) / size with size the
// largest |X_I - X_c|, so every entry is O(1). Rows: the listed dofs (all when empty).
Eigen::MatrixXd rigid_body_motions(const Vec& X, int dim, const std::vector<Index>& dofs = {});
// The same motions with orthonormal columns (Euclidean; with M = m I, M-orthogonal too).
Eigen::MatrixXd rigid_body_modes(const Vec& X, int dim);

}  // namespace lpm
