// The band cell of the regularisation (docs/theory.md §5) at a lattice orientation other than
// an axis: a straight crack band whose normal is a symmetric lattice direction, the diagonal
// (1,1) of the square lattice, or (1,1,0) and (1,1,1) of the simple-cubic one.
//
// The lattice planes N.x = p (N the band's primitive integer normal) are equivalent particle
// rows, a/|N| apart, one particle per plane per period of area a^(dim-1) |N| along the band.
// A bond d of the lattice joins plane p to plane p + d.N, so the cell's bonds span up to two
// planes (the (1,1) second neighbour across the diagonal) and one plane's particle couples to
// the gaps of the planes near it through the non-local sums: the gap system is cyclic and
// banded, not tridiagonal, and is solved by a banded Cholesky factor of the gaps but the
// band's, numbered outwards from the band (dense elimination where that fails). The mirror
// symmetries of these orientations (x <-> y for (1,1); x <-> y, z -> -z for (1,1,0); the
// permutations for (1,1,1)) map n to n and keep the planes moving along n only; the lateral strain
// along the band is the elastic far field's. Everything else, the Eq. 18 stress (principal values
// of the full tensor), the Rankine history, Eq. 5, the path following and the integral of the
// dissipation rate (2.1), is the axis cell's (regularization.cpp).
#pragma once
#include <Eigen/Dense>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "engine/model/regularization.hpp"

namespace lpm {

// What the path following of band_dissipation needs from a cell of R periodic rows.
class BandCellModel {
 public:
  virtual ~BandCellModel() = default;
  virtual int rows() const = 0;
  // Crack area per particle per row (2D: per unit thickness) [m^2 or m].
  virtual double area() const = 0;
  // Equilibrium for the damage D with the gap of rows band, band + 1 held at w: the gaps,
  // the elongations, the non-local sums and every row's largest principal stress.
  virtual void solve(const Eigen::VectorXd& D, int band, double w) = 0;
  virtual const Eigen::VectorXd& sigma1() const = 0;
  virtual const Eigen::VectorXd& elongations() const = 0;
  virtual const Eigen::VectorXd& nonlocal_sums() const = 0;
  // sum_b k_b dl_b^2 dD_b + T/2 sum_I S_I^2 dD_I (2.1) for the elongations dl and sums S.
  virtual double dissipation_rate(const Eigen::VectorXd& dD, const Eigen::VectorXd& dl,
                                  const Eigen::VectorXd& S) const = 0;
  double dissipation_rate(const Eigen::VectorXd& dD) const {
    return dissipation_rate(dD, elongations(), nonlocal_sums());
  }
};

// The band's normal as written in BandCell::normal: zero for the axis cell of
// regularization.cpp. Throws lpm::Error for a normal that is not one of the symmetric
// orientations of the model's lattice (any sign and order of (0,1), (1,1) in 2D; of
// (1,0,0), (1,1,0), (1,1,1) in 3D).
bool oriented(const BandCell& cell);
std::unique_ptr<BandCellModel> oriented_band_cell(const Material& material, Model model,
                                                  double spacing, const std::array<int, 3>& normal,
                                                  int rows);

// The quasi-static path of a cell from the peak to separation, and its dissipation (the
// body of band_dissipation, for any cell).
BandResult follow_band_path(BandCellModel& cell, const Material& material, double H_S,
                            const BandCell& options);

// The lattice's bond directions as the band cells hold them, one of each opposite pair: 4
// in 2D (square), 9 in 3D (simple cubic), in the order the cells number their bonds.
const std::vector<std::array<int, 3>>& half_bond_directions(int dim);
// The lateral strain per unit band force of a far field in uniaxial tension across a band
// whose crack area per particle row is `area` (-nu/E in plane stress and 3D, -nu(1+nu)/E in
// plane strain, over the area).
double far_field_lateral_strain(const Material& material, Model model, double area);

// The lattice diagonal of the model: (1,1) in 2D, (1,1,1) in 3D.
std::array<int, 3> lattice_diagonal(Model model);

// energy_consistent_H_S for a band of the given normal (zero: the axis), in a cell of
// |N| times the axis cell's rows (rounded up to even), which spans the same length across
// the band, the planes being a/|N| apart.
double energy_consistent_H_S_oriented(const Material& material, Model model, double spacing,
                                      const std::array<int, 3>& normal);

}  // namespace lpm

namespace lpm {

// The "isotropic" regularisation (docs/theory.md §5): each particle's H_S from its crack
// normal n, fixed at onset, between the band cells' H_S at the lattice's symmetric normals.
// 2D: log H_S = log H_axis + w(n) (log H_diagonal - log H_axis), w(n) = (|n_x| + |n_y| - 1) /
// (sqrt 2 - 1), the shape of the crack-band width projected on the normal (Oliver 1989), 0
// along an axis and 1 along the diagonal. 3D: log H_S = l0 + w(n) (l1 - l0) + sqrt 3 min|n_i|
// (l2 - l0 - (sqrt 3 - 1)/(sqrt 2 - 1) (l1 - l0)), l0, l1, l2 the logs of the (100), (110)
// and (111) values and w(n) = (sum |n_i| - 1)/(sqrt 2 - 1): the 2D rule on the (100)-(110)
// edge, each cell's value at its normal, one value everywhere when the three agree.
struct OrientedH_S {
  double axis = 0.0, diagonal = 0.0;
  double face = 0.0;  // 3D: the (110) value; diagonal is (111)'s
  int dim = 2;
  // The orientations whose band cell found no H_S (a lattice too coarse for them, or a path
  // that did not converge), which take the axis value instead, and why; empty when none.
  std::string fallback;
  double operator()(const double* n) const;
};

}  // namespace lpm
