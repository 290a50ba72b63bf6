#include "engine/model/operators.hpp"

#include <cmath>

namespace lpm {

namespace {
using Triplet = Eigen::Triplet<double, int>;

SpMat from_triplets(Index rows, Index cols, const std::vector<Triplet>& t) {
  SpMat m(rows, cols);
  m.setFromTriplets(t.begin(), t.end());
  m.makeCompressed();
  return m;
}

// Voigt pairs (i, j) of n (x) n: 2D xx, yy, xy; 3D xx, yy, zz, yz, xz, xy.
constexpr int kVoigt2[3][2] = {{0, 0}, {1, 1}, {0, 1}};
constexpr int kVoigt3[6][2] = {{0, 0}, {1, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}};
}  // namespace

Operators assemble_operators(const Body& body) {
  const Lattice& lat = body.lattice();
  const Vec& X = lat.reference_position();
  const auto& bonds = lat.bonds();
  Operators ops;
  ops.dim = lat.dim();
  ops.voigt = ops.dim == 2 ? 3 : 6;
  ops.particles = lat.count();
  ops.bonds = static_cast<Index>(bonds.size());
  ops.dofs = ops.particles * ops.dim;
  const BondStiffness st =
      bond_stiffness(body.material(), body.model(), body.spacing(), body.thickness());
  ops.T = st.T;
  const double V = body.particle_volume();
  ops.mass = body.material().rho * V;
  ops.bond_counts = lat.bond_counts();
  const int full = lat.full_bond_count();
  const int dim = ops.dim;

  std::vector<Triplet> tb, tc, tp;
  tb.reserve(bonds.size() * 2 * dim);
  tc.reserve(bonds.size() * 2);
  tp.reserve(bonds.size() * 2 * ops.voigt);
  ops.k.resize(ops.bonds);
  for (Index b = 0; b < ops.bonds; ++b) {
    const Bond& bond = bonds[b];
    double n[3] = {0, 0, 0}, L2 = 0;
    for (int a = 0; a < dim; ++a) {
      n[a] = X[bond.i * dim + a] - X[bond.j * dim + a];
      L2 += n[a] * n[a];
    }
    const double L = std::sqrt(L2);
    for (int a = 0; a < dim; ++a) n[a] /= L;
    // Eq. 3: dl_IJ = 1/2 n_IJ . (u_I - u_J); exact zeros of axis-aligned bonds are left out.
    for (int a = 0; a < dim; ++a) {
      if (n[a] == 0.0) continue;
      tb.emplace_back(b, bond.i * dim + a, 0.5 * n[a]);
      tb.emplace_back(b, bond.j * dim + a, -0.5 * n[a]);
    }
    tc.emplace_back(bond.i, b, 1.0);
    tc.emplace_back(bond.j, b, 1.0);
    ops.k[b] = bond.kind == 0 ? st.k1 : st.k2;
    // Eq. 18 with half length L/2 and the boundary-corrected volume V* = V n_bonds / n_full.
    for (int end : {bond.i, bond.j}) {
      const double Vs = V * ops.bond_counts[end] / full;
      for (int c = 0; c < ops.voigt; ++c) {
        const int* ij = dim == 2 ? kVoigt2[c] : kVoigt3[c];
        const double nn = n[ij[0]] * n[ij[1]];
        if (nn == 0.0) continue;
        tp.emplace_back(static_cast<int>(c * ops.particles + end), b, -(0.5 * L) / Vs * nn);
      }
    }
  }
  ops.B = from_triplets(ops.bonds, ops.dofs, tb);
  ops.Bt = SpMat(ops.B.transpose());
  ops.C = from_triplets(ops.particles, ops.bonds, tc);
  ops.Ct = SpMat(ops.C.transpose());
  ops.P = from_triplets(ops.voigt * ops.particles, ops.bonds, tp);
  ops.Bt.makeCompressed();
  ops.Ct.makeCompressed();
  return ops;
}

}  // namespace lpm
