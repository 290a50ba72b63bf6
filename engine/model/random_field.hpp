// Random fields of a material parameter (docs/theory.md §10): a stationary standard Gaussian
// field with a given correlation, made on the lattice's cell grid by circulant embedding
// and FFT, mapped point by point to a normal, lognormal or Weibull marginal.
#pragma once
#include <array>
#include <cstdint>
#include <string>

#include "engine/core/types.hpp"

namespace lpm {

class Lattice;

struct RandomField {
  enum class Kernel { Gaussian, Exponential };
  enum class Marginal { Normal, Lognormal, Weibull };
  // The underlying Gaussian field's correlation rho(r): exp(-(r/l)^2) or exp(-r/l); l = 0
  // draws an independent value per particle.
  double correlation_length = 0.0;  // [m]
  Kernel kernel = Kernel::Gaussian;
  Marginal marginal = Marginal::Normal;
  double mean = 0.0;  // of the marginal (of a particle of reference_volume, when given)
  // Coefficient of variation of the marginal. A Weibull marginal takes weibull_modulus
  // instead (or this, and the modulus is the one with this CoV).
  double cov = 0.0;
  double weibull_modulus = 0.0;
  // Weibull only: a particle of volume V takes (V / V_ref)^(-1/m) times its value
  // (weakest-link scaling); 0 leaves the values as drawn.
  double reference_volume = 0.0;
  std::uint64_t seed = 1;
};

// Throws lpm::Error naming the field and its allowed values: mean > 0, cov >= 0 (and < 10),
// correlation_length >= 0, a Weibull modulus in [0.5, 100] or a CoV that has one, a
// reference volume > 0 with a Weibull marginal only.
void validate(const RandomField& field);
// "lognormal(mean=3e6, cov=0.05, gaussian l=0.002, seed=7)" for messages and the run file.
std::string describe(const RandomField& field);
// The Weibull modulus of a field (given, or the one whose CoV is field.cov).
double weibull_modulus(const RandomField& field);
const char* to_string(RandomField::Kernel kernel);
const char* to_string(RandomField::Marginal marginal);

// The standard Gaussian field (mean 0, variance 1, correlation rho) at the cells of the
// lattice's box, cell (i, j, k) at offset i + n_x (j + n_y k); a function of the seed, the
// kernel, l / Dp and the box's cell counts only, so that any numbering, any band or part of
// the lattice and any number of threads or processes read the same values.
Arr standard_gaussian_cells(const RandomField& field, int dim, double spacing,
                            const std::array<Index, 3>& cells);
// The marginal's value for a standard normal g (before volume scaling).
double marginal_value(const RandomField& field, double g);
// The field's values at every cell of the lattice's box (in standard_gaussian_cells' order):
// the marginal of the Gaussian field, scaled by (V / V_ref)^(-1/m) when asked.
Arr cell_values(const RandomField& field, const Lattice& lattice, double particle_volume);
// The values of the lattice's particles, in their order, from cell_values.
Arr at_particles(const Arr& cell_values, const Lattice& lattice);
// Both: the field's values at the lattice's particles.
Arr sample(const RandomField& field, const Lattice& lattice, double particle_volume);

}  // namespace lpm
