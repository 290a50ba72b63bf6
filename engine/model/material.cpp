#include "engine/model/material.hpp"

#include <cmath>

#include "engine/core/types.hpp"

namespace lpm {

std::string to_string(Model model) {
  switch (model) {
    case Model::PlaneStress: return "plane_stress";
    case Model::PlaneStrain: return "plane_strain";
    case Model::ThreeD: return "3d";
  }
  return "?";
}

Model model_from_string(const std::string& name) {
  if (name == "plane_stress") return Model::PlaneStress;
  if (name == "plane_strain") return Model::PlaneStrain;
  if (name == "3d") return Model::ThreeD;
  throw Error("unknown model '" + name + "' (expected plane_stress, plane_strain or 3d)");
}

void validate(const Material& m, Model model) {
  LPM_REQUIRE(std::isfinite(m.E) && m.E > 0, "Young's modulus E = ", m.E, " must be > 0");
  LPM_REQUIRE(std::isfinite(m.rho) && m.rho > 0, "density rho = ", m.rho, " must be > 0");
  validate_wave_speed(m);
  // The isotropic range of the 3D material, open at 1/2 where plane strain and 3D
  // (1 - 2 nu in Table 1) become singular; plane stress stays finite at 1/2.
  if (model == Model::PlaneStress) {
    LPM_REQUIRE(m.nu > -1.0 && m.nu <= 0.5, "Poisson's ratio nu = ", m.nu,
                " is outside the plane-stress range -1 < nu <= 0.5");
  } else {
    LPM_REQUIRE(m.nu > -1.0 && m.nu < 0.5, "Poisson's ratio nu = ", m.nu, " is outside the ",
                to_string(model), " range -1 < nu < 0.5");
  }
  if (m.strength) {
    LPM_REQUIRE(std::isfinite(*m.strength) && *m.strength > 0, "strength = ", *m.strength,
                " must be > 0");
  }
  if (m.fracture_energy) {
    LPM_REQUIRE(std::isfinite(*m.fracture_energy) && *m.fracture_energy > 0, "fracture energy Gf = ",
                *m.fracture_energy, " must be > 0");
  }
  if (m.compressive_strength)
    LPM_REQUIRE(std::isfinite(*m.compressive_strength) && m.strength &&
                    *m.compressive_strength > *m.strength,
                "compressive_strength = ", *m.compressive_strength,
                " Pa must exceed the (tensile) strength",
                m.strength ? detail::concat(" ", *m.strength, " Pa") : "");
  if (m.friction_angle)
    LPM_REQUIRE(
        std::isfinite(*m.friction_angle) && *m.friction_angle >= 0 && *m.friction_angle < 90,
        "friction_angle = ", *m.friction_angle, " degrees must lie in [0, 90)");
  if (m.compressive_fracture_energy)
    LPM_REQUIRE(std::isfinite(*m.compressive_fracture_energy) && *m.compressive_fracture_energy > 0,
                "Gc = ", *m.compressive_fracture_energy, " J/m^2 must be > 0");
  for (const auto* f : {&m.strength_field, &m.fracture_energy_field})
    if (*f) validate(**f);
  LPM_REQUIRE(!m.strength_field || (m.strength && *m.strength == m.strength_field->mean),
              "a strength field's material has the field's mean as its strength");
  LPM_REQUIRE(!m.fracture_energy_field ||
                  (m.fracture_energy && *m.fracture_energy == m.fracture_energy_field->mean),
              "a G_f field's material has the field's mean as its G_f");
}

BandCellRange band_cell_range(Model model) {
  BandCellRange r;
  switch (model) {
    // Measured at the corners (docs/theory.md §5, "Supported inputs"): past the nu ends the
    // band cell's histories stall or its band stops localising in 128 rows; l_ch / Dp is
    // capped where every nu end was measured.
    case Model::PlaneStress: r = {-0.8, 0.5, 1000}; break;
    case Model::PlaneStrain: r = {-0.8, 0.45, 1000}; break;
    case Model::ThreeD: r = {-0.8, 0.4, 1000}; break;
  }
  return r;
}

std::string describe_band_cell_range(Model model) {
  const BandCellRange r = band_cell_range(model);
  return detail::concat("nu in [", r.nu_min, ", ", r.nu_max, "], l_ch / Dp <= ", r.max_slenderness);
}

void validate_band_cell(const Material& m, Model model, double spacing) {
  const BandCellRange r = band_cell_range(model);
  const double lch = 2 * *m.fracture_energy * m.E / (*m.strength * *m.strength);
  const char* instead = " (docs/theory.md §5). Give H_S= or lstar= explicitly, or use "
                        "regularization = 'paper'";
  LPM_REQUIRE(m.nu >= r.nu_min && m.nu <= r.nu_max, "the energy-consistent regularisation "
              "supports Poisson's ratio ", r.nu_min, " <= nu <= ", r.nu_max, " in ",
              to_string(model), ", not nu = ", m.nu, instead);
  // A strength of 1e300 Pa gave l_ch = 0 (underflow) and then H_S = NaN from the cell.
  LPM_REQUIRE(std::isfinite(lch) && lch > 0, "the material's l_ch = 2 Gf E / strength^2 = ", lch,
              " m (strength = ", *m.strength, " Pa, Gf = ", *m.fracture_energy, " J/m^2, E = ", m.E,
              " Pa) is no length a lattice can resolve: check the strength and Gf");
  LPM_REQUIRE(lch / spacing <= r.max_slenderness, "the energy-consistent regularisation "
              "supports l_ch / Dp <= ", r.max_slenderness, ", not l_ch / Dp = ", lch / spacing,
              " (l_ch = 2 Gf E / strength^2 = ", lch, " m, Dp = ", spacing, " m): coarsen Dp to at "
              "least ", lch / r.max_slenderness, " m", instead);
}

// No wave outruns light; the softest solids (gels of E ~ 1 Pa, rho ~ 1000 kg/m^3) carry
// waves at ~0.03 m/s. Outside these bounds E or rho is a slip (rho = 1e300 gives a stable
// step of 4e141 s, Eq. 15), not a material (docs/lua-api.md, lpm.material).
void validate_wave_speed(const Material& m) {
  const double c = std::sqrt(m.E / m.rho);
  LPM_REQUIRE(c >= kMinWaveSpeed && c <= kMaxWaveSpeed, "E = ", m.E, " Pa and rho = ", m.rho,
              " kg/m^3 give a wave speed sqrt(E/rho) = ", c,
              " m/s, outside what a solid can have [", kMinWaveSpeed, ", ", kMaxWaveSpeed,
              "] m/s (the speed of light), and a stable step ", "Dp/c of ", 1e-3 / c,
              " s at Dp = 1 mm; check E and rho (SI units: Pa, kg/m^3)");
}

BondStiffness bond_stiffness(const Material& m, Model model, double spacing, double thickness) {
  const double E = m.E, nu = m.nu;
  const double s2 = std::sqrt(2.0);
  BondStiffness b;
  switch (model) {  // Table 1
    case Model::PlaneStress: {
      const double Et = E * thickness;
      b.k1 = 2 * Et / (1 + nu);
      b.k2 = Et / (1 + nu);
      b.T = Et * (3 * nu - 1) / (2 * (1 + nu) * (1 - nu) * (1 + s2) * (1 + s2));
      break;
    }
    case Model::PlaneStrain: {
      const double Et = E * thickness;
      b.k1 = 2 * Et / (1 + nu);
      b.k2 = Et / (1 + nu);
      b.T = Et * (4 * nu - 1) / ((1 + nu) * (1 - 2 * nu) * (2 + s2) * (2 + s2));
      break;
    }
    case Model::ThreeD: {
      const double Ea = E * spacing;
      b.k1 = Ea / (1 + nu);
      b.k2 = Ea / (1 + nu);
      b.T = Ea * (4 * nu - 1) / (2 * (1 + nu) * (1 - 2 * nu) * (1 + 2 * s2) * (1 + 2 * s2));
      break;
    }
  }
  // T is exactly zero at nu = 1/3 (plane stress) and 1/4 (otherwise) in exact arithmetic;
  // round-off in 3 nu - 1 must not switch the non-local products back on.
  const double scale = std::max(b.k1, b.k2);
  if (std::abs(b.T) < 1e-14 * scale) b.T = 0.0;
  return b;
}

WaveSpeeds wave_speeds(const Material& m, Model model) {
  WaveSpeeds w;
  const double E = m.E, nu = m.nu, rho = m.rho;
  w.longitudinal = model == Model::PlaneStress
                       ? std::sqrt(E / (rho * (1 - nu * nu)))
                       : std::sqrt(E * (1 - nu) / (rho * (1 + nu) * (1 - 2 * nu)));
  w.shear = std::sqrt(E / (2 * rho * (1 + nu)));
  // Rayleigh: (2 - x)^2 = 4 sqrt(1 - x) sqrt(1 - x cs^2/cl^2), x = (cR/cs)^2 in (0, 1).
  const double r = (w.shear * w.shear) / (w.longitudinal * w.longitudinal);
  auto g = [r](double x) {
    return (2 - x) * (2 - x) - 4 * std::sqrt(1 - x) * std::sqrt(1 - x * r);
  };
  // x = 0 is a trivial root with g ~ -2 x (1 - r) < 0 just above it, and g(1) = 1 > 0: the
  // Rayleigh root is the sign change g(lo) < 0 < g(hi) in between.
  double lo = 1e-6, hi = 1 - 1e-15;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (g(mid) > 0 ? hi : lo) = mid;
  }
  w.rayleigh = w.shear * std::sqrt(0.5 * (lo + hi));
  return w;
}

void hooke_matrix(const Material& m, Model model, double* C) {
  const double E = m.E, nu = m.nu;
  if (model == Model::ThreeD) {
    for (int i = 0; i < 36; ++i) C[i] = 0;
    const double f = E / ((1 + nu) * (1 - 2 * nu));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) C[i * 6 + j] = f * (i == j ? 1 - nu : nu);
    for (int i = 3; i < 6; ++i) C[i * 6 + i] = f * (1 - 2 * nu) / 2;
    return;
  }
  for (int i = 0; i < 9; ++i) C[i] = 0;
  if (model == Model::PlaneStress) {
    const double f = E / (1 - nu * nu);
    C[0] = C[4] = f;
    C[1] = C[3] = f * nu;
    C[8] = f * (1 - nu) / 2;
  } else {
    const double f = E / ((1 + nu) * (1 - 2 * nu));
    C[0] = C[4] = f * (1 - nu);
    C[1] = C[3] = f * nu;
    C[8] = f * (1 - 2 * nu) / 2;
  }
}

}  // namespace lpm
