// The regularisation of the damage law (Eqs. 6-10): the softening parameter H_S of Eq. 5
// chosen so that a straight crack band of the lattice dissipates G_f per unit crack area
// (docs/theory.md §5), or the paper's literal l* = factor x Dp.
//
// The band cell. A straight band along a lattice axis (normal y) in an infinite body under
// uniaxial far-field tension is translation-invariant along the band, so one column of R
// particles, periodic in x (and z) and in y, holds the whole state: the gaps g_p between
// rows p and p+1 (the rows move only in y, by the mirror symmetries x -> -x, z -> -z) and
// the lateral strain, which is that of the elastic far field, eps_lat = c sigma. The cell
// carries every bond of the lattice (first and second neighbours, Table 1), the non-local
// sum S_I, the particle stress of Eq. 18, the Rankine history and Eq. 5 per particle, and
// D_IJ = (D_I + D_J)/2. Equilibrium is one uniform force across every gap, dW/dg_p = F.
// The path is followed quasi-statically with the opening of the band's gap as the control
// (monotone through the snap-back), every particle damaging by its own history; the band is
// seeded on two rows by an imperfection of 1e-9 in their stress. The energy dissipated on
// the way to separation is integrated from the damage rate,
//   dE = sum_b k_b dl_b^2 dD_b + (T/2) sum_I S_I^2 dD_I,
// which is -dW/dD for W = sum k (1 - D_b) dl^2 + (T/2) sum (1 - D) S^2 (docs/theory.md §2).
#pragma once
#include <array>
#include <vector>

#include "engine/model/damage_law.hpp"
#include "engine/model/material.hpp"

namespace lpm {

// Energy: the band cell along a lattice axis; Isotropic: each particle's H_S from its crack
// normal between the axis and diagonal cells (engine/model/band_cell.hpp); Paper: l* = Dp.
enum class Regularization { Energy, Paper, Isotropic };
std::string to_string(Regularization r);
// "energy", "isotropic" or "paper"; throws lpm::Error otherwise.
Regularization regularization_from_string(const std::string& name);


struct BandCell {
  int rows = 16;         // particles in the periodic column; the band is rows R/2-1, R/2
  int path_points = 400; // steps of the opening from the peak to separation (halved where needed)
  // The band's lattice normal (integer components; engine/model/band_cell.hpp): zero for the
  // band along an axis (normal y), the cell above.
  std::array<int, 3> normal{0, 0, 0};
  // The band's centre: between two rows (2, seeded on both) or on one row (1), the path kept
  // mirror-symmetric about it; or 0, no symmetry imposed (rows R/2-1 and R/2 seeded, the
  // second by half as much), a diagnostic: the band may grow to one side (docs/theory.md §5).
  int centred_rows = 2;
};

struct BandResult {
  double dissipation = 0.0;  // energy per unit crack area [J/m^2]
  double ratio = 0.0;        // dissipation / G_f
  double band_rows = 0.0;    // sum of D over the column at separation (the band's width in rows)
  std::vector<double> damage;  // D of each row at separation
  int max_newton = 0;        // largest iteration count of a step (a convergence diagnostic)
  // No damage in the two rows farthest from the band. When there is, the path stops there
  // and dissipation, ratio, band_rows and damage are its state at that point.
  bool localised = true;
  bool converged = true;     // every step's histories converged to 1e-2 (relative)
  double worst_residual = 0.0;
  // Largest stress above the strength, over sigma_U, in a row held elastic because no row
  // beside it had damaged (0 when the band spread row by row without being held).
  double held = 0.0;
  int halved = 0;  // steps halved on the path (at most kBandHalvings)
};
// Halvings of a step allowed over one path; the benchmarks' cells need none.
inline constexpr int kBandHalvings = 100;

// What the band cell dissipates with softening parameter H_S (> 0). material must have
// strength and G_f; thickness is t_h in 2D, ignored in 3D.
BandResult band_dissipation(const Material& material, Model model, double spacing, double H_S,
                            const BandCell& cell = {});

// The H_S for which the band cell dissipates G_f (ratio 1 to 1e-6). Throws lpm::Error when
// no H_S can: even an instantaneous drop (H_S -> infinity) dissipates more than G_f, which
// happens when l_ch = 2 G_f E / sigma_U^2 is too small for the lattice spacing; the message
// names both lengths. Refuses, before any evaluation, a material or spacing outside
// band_cell_range (material.hpp: validate_band_cell), and polls check_interrupt
// (engine/core/interrupt.hpp) at each evaluation and step of the path. Every loop is bounded
// (docs/theory.md §5, "Bounded").
double energy_consistent_H_S(const Material& material, Model model, double spacing,
                             const BandCell& cell = {});

}  // namespace lpm
