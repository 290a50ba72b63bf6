// The bond operators, assembled once from the bond list (docs/theory.md §3):
//   dl = B u            half-bond elongations, dl_IJ = 1/2 n_IJ . (u_I - u_J)   (Eq. 3)
//   S  = C dl           non-local sums over first and second neighbours together (Eq. 3)
//   F  = 2 B^T f        particle forces from bond forces                         (Eq. 2)
//   sigma = P f0        particle stress from undamaged bond forces                (Eq. 18)
// Each matrix is row-major with its transpose stored beside it, so every product is a
// row-parallel sparse matrix-vector product.
#pragma once
#include "engine/model/body.hpp"
#include "engine/model/material.hpp"
#include "engine/core/types.hpp"

namespace lpm {

struct Operators {
  Index particles = 0, bonds = 0, dofs = 0;
  int dim = 2;
  int voigt = 3;  // stress components: 3 in 2D (xx, yy, xy), 6 in 3D (xx, yy, zz, yz, xz, xy)
  SpMat B, Bt;    // bonds x dofs, and its transpose
  SpMat C, Ct;    // particles x bonds unsigned incidence, and its transpose
  // (voigt * particles) x bonds, component-major rows (row c * particles + I):
  // P_(c,I),b = -(L_b/2) / V*_I (n_b (x) n_b)_c for both ends I of bond b, with the
  // boundary-corrected volume V*_I = V n_bonds(I) / n_full.
  SpMat P;
  Vec k;          // bond stiffness k1 or k2 per bond (Table 1)
  double T = 0.0; // non-local stiffness (Table 1)
  double mass = 0.0;  // rho V, the same for every particle
  std::vector<int> bond_counts;  // per particle, as built (notches count as missing)
};

Operators assemble_operators(const Body& body);

}  // namespace lpm
