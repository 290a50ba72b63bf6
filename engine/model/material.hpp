// Elastic and fracture constants, the plane/3D model, Table 1's bond stiffness and the
// wave speeds that set the stable time step (docs/theory.md §6).
#pragma once
#include <optional>
#include <string>

#include "engine/model/random_field.hpp"

namespace lpm {

enum class Model { PlaneStress, PlaneStrain, ThreeD };

std::string to_string(Model model);
// "plane_stress", "plane_strain" or "3d"; throws lpm::Error otherwise.
Model model_from_string(const std::string& name);
inline int dimension(Model model) { return model == Model::ThreeD ? 3 : 2; }

struct Material {
  double E = 0.0;    // Young's modulus [Pa]
  double nu = 0.0;   // Poisson's ratio
  double rho = 0.0;  // density [kg/m^3]
  std::optional<double> strength;         // sigma_U [Pa]; absent: elastic only
  std::optional<double> fracture_energy;  // G_f [J/m^2]
  // Random fields of strength and G_f (docs/theory.md §10): each particle takes the field's
  // value at its cell; strength and fracture_energy above are then the fields' means.
  std::optional<RandomField> strength_field, fracture_energy_field;
  // The Mohr-Coulomb criterion's (damage_criterion = "mohr_coulomb", docs/theory.md §11):
  // uniaxial compressive strength f_c [Pa], friction angle phi [degrees] and the fracture
  // energy of the compressive-shear branch G_c [J/m^2].
  std::optional<double> compressive_strength, friction_angle, compressive_fracture_energy;
  bool can_damage() const { return strength.has_value() && fracture_energy.has_value(); }
  bool varies_by_particle() const {
    return strength_field.has_value() || fracture_energy_field.has_value();
  }
};

// Throws lpm::Error naming the value and its allowed range: E, rho > 0; nu in the model's
// range (plane stress -1 < nu <= 1/2, plane strain and 3D -1 < nu < 1/2); strength, G_f > 0.
void validate(const Material& material, Model model);
// The part of validate that needs no model: the bar wave speed sqrt(E / rho), which sets
// the stable step Dp / c (Eq. 15), must lie in [kMinWaveSpeed, kMaxWaveSpeed].
inline constexpr double kMinWaveSpeed = 1e-3;       // [m/s]
inline constexpr double kMaxWaveSpeed = 299792458;  // [m/s], the speed of light
void validate_wave_speed(const Material& material);

// The inputs for which the band cell of the energy-consistent regularisation
// (regularization.hpp, docs/theory.md §5) can be followed to separation: Poisson's ratio in
// [nu_min, nu_max] for the model and l_ch / Dp = 2 G_f E / (strength^2 Dp) at most
// max_slenderness. (Its lower end, where even a brittle drop dissipates more than G_f, is
// found by the calibration itself and refused there.)
struct BandCellRange {
  double nu_min = 0.0, nu_max = 0.0;
  double max_slenderness = 0.0;
};
BandCellRange band_cell_range(Model model);
// "nu in [a, b], l_ch / Dp <= c" for messages.
std::string describe_band_cell_range(Model model);
// Throws lpm::Error unless the material (with strength and G_f) and the spacing lie in
// band_cell_range(model), naming the input, the range and what to give instead.
void validate_band_cell(const Material& material, Model model, double spacing);

// Table 1. thickness is t_h in 2D and ignored in 3D (where Dp enters instead).
struct BondStiffness {
  double k1 = 0.0;  // first neighbours (distance Dp)
  double k2 = 0.0;  // second neighbours (distance sqrt(2) Dp)
  double T = 0.0;   // non-local volumetric stiffness; zero at nu = 1/3 (plane stress), 1/4 otherwise
};
BondStiffness bond_stiffness(const Material& material, Model model, double spacing,
                             double thickness);

struct WaveSpeeds {
  double longitudinal = 0.0;  // c_l in plane stress, c_d in plane strain and 3D
  double shear = 0.0;
  double rayleigh = 0.0;      // from the Rayleigh equation with this model's c_l
};
WaveSpeeds wave_speeds(const Material& material, Model model);

// Plane-stress/plane-strain/3D constitutive matrix C (Voigt: xx,yy,xy or xx,yy,zz,yz,xz,xy
// with engineering shear strain), for the patch test and stress checks.
void hooke_matrix(const Material& material, Model model, double* C /* nv*nv, row-major */);

}  // namespace lpm
