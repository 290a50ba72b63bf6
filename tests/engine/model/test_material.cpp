// Material constants, Table 1 and wave speeds (paper Table 1, docs/theory.md §3 and §7).
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <vector>

#include "engine/model/material.hpp"
#include "engine/core/types.hpp"
#include "../support.hpp"

using namespace lpm;
using lpm::test::concrete;
using lpm::test::steel;
using lpm::test::with_nu;

namespace {

int voigt_size(Model model) { return model == Model::ThreeD ? 6 : 3; }

std::vector<double> hooke(const Material& m, Model model) {
  const int nv = voigt_size(model);
  std::vector<double> C(nv * nv, 0.0);
  hooke_matrix(m, model, C.data());
  return C;
}

// The bond directions around a particle of the infinite lattice, with their lengths.
struct Direction {
  std::array<double, 3> n;
  double length;
  int kind;
};
std::vector<Direction> lattice_directions(int dim, double a) {
  std::vector<Direction> dirs;
  const int lo = dim == 2 ? 0 : -1;
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j)
      for (int k = lo; k <= (dim == 2 ? 0 : 1); ++k) {
        const int nonzero = (i != 0) + (j != 0) + (k != 0);
        if (nonzero == 0 || nonzero == 3) continue;
        const double len = std::sqrt(static_cast<double>(nonzero));
        dirs.push_back({{i / len, j / len, k / len}, len * a, nonzero - 1});
      }
  return dirs;
}

}  // namespace

TEST_SUITE("material") {

TEST_CASE("hooke_matrix is the isotropic plane-stress, plane-strain and 3D stiffness") {
  // Closed forms of linear isotropic elasticity with engineering shear strain.
  const Material m = with_nu(steel(), 0.27);
  const double E = m.E, nu = m.nu;
  // Tolerance: the same few floating-point operations in another order (a few ulp).
  const double tol = 1e-14;
  {
    const auto C = hooke(m, Model::PlaneStress);
    const double c = E / (1 - nu * nu);
    const double expected[9] = {c, c * nu, 0, c * nu, c, 0, 0, 0, c * (1 - nu) / 2};
    for (int i = 0; i < 9; ++i) CHECK(C[i] == doctest::Approx(expected[i]).epsilon(tol).scale(E));
  }
  {
    const auto C = hooke(m, Model::PlaneStrain);
    const double c = E / ((1 + nu) * (1 - 2 * nu));
    const double expected[9] = {c * (1 - nu), c * nu, 0, c * nu, c * (1 - nu), 0,
                                0, 0, c * (1 - 2 * nu) / 2};
    for (int i = 0; i < 9; ++i) CHECK(C[i] == doctest::Approx(expected[i]).epsilon(tol).scale(E));
  }
  {
    const auto C = hooke(m, Model::ThreeD);
    const double lambda = E * nu / ((1 + nu) * (1 - 2 * nu)), mu = E / (2 * (1 + nu));
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) {
        double expected = 0.0;
        if (i < 3 && j < 3) expected = lambda + (i == j ? 2 * mu : 0.0);
        if (i >= 3 && i == j) expected = mu;
        CHECK(C[6 * i + j] == doctest::Approx(expected).epsilon(tol).scale(E));
      }
  }
}

TEST_CASE("bond_stiffness follows Table 1 and T vanishes at nu = 1/3 (plane stress) and 1/4 (plane strain, 3D)") {
  const double t = 0.009, a = 1e-3;
  const double s2 = std::sqrt(2.0);
  for (double nu : {0.2, 0.3, 1.0 / 3.0, 0.25, -0.1}) {
    CAPTURE(nu);
    const Material m = with_nu(steel(), nu);
    const double E = m.E;
    const auto ps = bond_stiffness(m, Model::PlaneStress, a, t);
    CHECK(ps.k1 == doctest::Approx(2 * E * t / (1 + nu)).epsilon(1e-14));
    CHECK(ps.k2 == doctest::Approx(E * t / (1 + nu)).epsilon(1e-14));
    CHECK(ps.T == doctest::Approx(E * t * (3 * nu - 1) /
                                  (2 * (1 + nu) * (1 - nu) * (1 + s2) * (1 + s2)))
                      .epsilon(1e-14)
                      .scale(E * t));
    const auto pe = bond_stiffness(m, Model::PlaneStrain, a, t);
    CHECK(pe.k1 == doctest::Approx(2 * E * t / (1 + nu)).epsilon(1e-14));
    CHECK(pe.k2 == doctest::Approx(E * t / (1 + nu)).epsilon(1e-14));
    CHECK(pe.T == doctest::Approx(E * t * (4 * nu - 1) /
                                  ((1 + nu) * (1 - 2 * nu) * (2 + s2) * (2 + s2)))
                      .epsilon(1e-14)
                      .scale(E * t));
    const auto d3 = bond_stiffness(m, Model::ThreeD, a, t);  // Dp replaces t in 3D
    CHECK(d3.k1 == doctest::Approx(E * a / (1 + nu)).epsilon(1e-14));
    CHECK(d3.k2 == doctest::Approx(E * a / (1 + nu)).epsilon(1e-14));
    CHECK(d3.T == doctest::Approx(E * a * (4 * nu - 1) /
                                  (2 * (1 + nu) * (1 - 2 * nu) * (1 + 2 * s2) * (1 + 2 * s2)))
                      .epsilon(1e-14)
                      .scale(E * a));
  }
  // docs/theory.md §3: T = 0 at nu = 1/3 (plane stress) and 1/4 (plane strain, 3D), and
  // negative below. Exact zeros are what lets the engine skip the non-local term.
  CHECK(bond_stiffness(with_nu(steel(), 1.0 / 3.0), Model::PlaneStress, a, t).T ==
        doctest::Approx(0.0).scale(steel().E * t * 1e-15));
  CHECK(bond_stiffness(with_nu(steel(), 0.25), Model::PlaneStrain, a, t).T == 0.0);
  CHECK(bond_stiffness(with_nu(steel(), 0.25), Model::ThreeD, a, t).T == 0.0);
  CHECK(bond_stiffness(with_nu(steel(), 0.2), Model::PlaneStress, a, t).T < 0.0);
  CHECK(bond_stiffness(with_nu(steel(), 0.2), Model::PlaneStrain, a, t).T < 0.0);
  CHECK(bond_stiffness(with_nu(steel(), 0.2), Model::ThreeD, a, t).T < 0.0);
}

TEST_CASE("Table 1 with Eq. 3 and Eq. 18 gives Hooke's law on the infinite lattice") {
  // docs/theory.md §3: under uniform strain every bond of an interior particle has
  // dl = 1/2 L n.eps.n, every particle the same S = sum dl, so f = -k dl - T S and
  // sigma = -(1/V) sum (L/2) f n(x)n. That must equal C eps exactly, for every nu: this is the
  // claim that Table 1 is exact. Independent of the lattice code; uses only Table 1 and C.
  const double a = 2e-3, t = 0.01;
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    const int dim = dimension(model), nv = voigt_size(model);
    for (double nu : {0.2, 0.3, 0.25, 1.0 / 3.0, 0.45, -0.3}) {
      CAPTURE(to_string(model));
      CAPTURE(nu);
      const Material m = with_nu(concrete(), nu);
      const auto ks = bond_stiffness(m, model, a, t);
      const double V = dim == 2 ? a * a * t : a * a * a;
      // A general strain: all components non-zero, tensor form.
      double eps[3][3] = {{1.0e-4, 0.35e-4, -0.2e-4}, {0.35e-4, -0.6e-4, 0.4e-4},
                          {-0.2e-4, 0.4e-4, 0.7e-4}};
      if (dim == 2) eps[0][2] = eps[1][2] = eps[2][0] = eps[2][1] = eps[2][2] = 0.0;
      const auto dirs = lattice_directions(dim, a);
      CHECK(dirs.size() == (dim == 2 ? 8u : 18u));
      std::vector<double> dl(dirs.size());
      double S = 0.0;
      for (size_t b = 0; b < dirs.size(); ++b) {
        double nen = 0.0;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) nen += dirs[b].n[i] * eps[i][j] * dirs[b].n[j];
        dl[b] = 0.5 * dirs[b].length * nen;
        S += dl[b];
      }
      std::vector<double> sigma(nv, 0.0);
      for (size_t b = 0; b < dirs.size(); ++b) {
        const double k = dirs[b].kind == 0 ? ks.k1 : ks.k2;
        const double f = -k * dl[b] - 0.5 * ks.T * (S + S);
        const auto nn = lpm::test::voigt_dyad(dirs[b].n.data(), dim);
        for (int c = 0; c < nv; ++c) sigma[c] -= (dirs[b].length / 2) * f * nn[c] / V;
      }
      std::vector<double> strain = dim == 2
          ? std::vector<double>{eps[0][0], eps[1][1], 2 * eps[0][1]}
          : std::vector<double>{eps[0][0], eps[1][1], eps[2][2],
                                2 * eps[1][2], 2 * eps[0][2], 2 * eps[0][1]};
      const auto C = hooke(m, model);
      double scale = 0.0;
      std::vector<double> expected(nv, 0.0);
      for (int i = 0; i < nv; ++i) {
        for (int j = 0; j < nv; ++j) expected[i] += C[nv * i + j] * strain[j];
        scale = std::max(scale, std::abs(expected[i]));
      }
      // Tolerance: ~30 floating-point terms of similar size; exact in exact arithmetic.
      for (int i = 0; i < nv; ++i) CHECK(std::abs(sigma[i] - expected[i]) <= 1e-13 * scale);
    }
  }
}

TEST_CASE("wave speeds match the table of docs/theory.md §7") {
  // docs/theory.md §7: values rounded to 1 m/s, hence a 0.5 m/s tolerance
  // (+ a hair for the rounding of the table itself).
  struct Row {
    Material m;
    double cs, cl_ps, cd, cr_ps, cr_pe;
  };
  Material js, ct;
  js.E = 28e9, js.nu = 0.2, js.rho = 2400.0;
  ct.E = 36e9, ct.nu = 0.18, ct.rho = 2400.0;
  const Row rows[] = {{steel(), 3022, 5109, 5654, 2769, 2803},
                      {concrete(), 2333, 3689, 3810, 2112, 2125},
                      {js, 2205, 3486, 3600, 1996, 2009},
                      {ct, 2521, 3937, 4036, 2276, 2288}};
  const double tol = 0.5 + 1e-6;
  for (const Row& r : rows) {
    CAPTURE(r.m.E);
    const auto ps = wave_speeds(r.m, Model::PlaneStress);
    const auto pe = wave_speeds(r.m, Model::PlaneStrain);
    const auto d3 = wave_speeds(r.m, Model::ThreeD);
    CHECK(std::abs(ps.shear - r.cs) <= tol);
    CHECK(std::abs(pe.shear - r.cs) <= tol);
    CHECK(std::abs(ps.longitudinal - r.cl_ps) <= tol);
    CHECK(std::abs(pe.longitudinal - r.cd) <= tol);
    CHECK(std::abs(d3.longitudinal - r.cd) <= tol);
    CHECK(std::abs(ps.rayleigh - r.cr_ps) <= tol);
    CHECK(std::abs(pe.rayleigh - r.cr_pe) <= tol);
    CHECK(std::abs(d3.rayleigh - r.cr_pe) <= tol);
    // The Rayleigh equation itself, (2 - x)^2 = 4 sqrt(1 - x) sqrt(1 - x cs^2/cl^2), to
    // round-off of a root found to machine precision.
    for (const auto& w : {ps, pe}) {
      const double x = std::pow(w.rayleigh / w.shear, 2);
      const double q = std::pow(w.shear / w.longitudinal, 2);
      const double residual = (2 - x) * (2 - x) - 4 * std::sqrt(1 - x) * std::sqrt(1 - x * q);
      CHECK(std::abs(residual) < 1e-9);
      CHECK(w.rayleigh < w.shear);
    }
  }
}

TEST_CASE("model names round-trip and unknown names are refused") {
  for (Model m : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD})
    CHECK(model_from_string(to_string(m)) == m);
  CHECK(to_string(Model::PlaneStress) == "plane_stress");
  CHECK(to_string(Model::PlaneStrain) == "plane_strain");
  CHECK(to_string(Model::ThreeD) == "3d");
  CHECK_THROWS_WITH_AS(model_from_string("plane_stres"), doctest::Contains("plane_stres"),
                       lpm::Error);
}

TEST_CASE("a material whose wave speed no solid has is refused (its stable step is absurd)") {
  // sqrt(E / rho) must lie in [kMinWaveSpeed, kMaxWaveSpeed] = [1 mm/s, the speed of light]:
  // rho = 1e300 gave dt = 4e141 s (Eq. 15), E = 1e300 one of 1e-152 s.
  Material m = concrete(true);
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    m.rho = 1e300;
    CHECK_THROWS_WITH_AS(validate(m, model),
                         doctest::Contains("wave speed sqrt(E/rho) = 1.78885e-145 m/s"),
                         lpm::Error);
    m.rho = 2450.0;
    m.E = 1e300;
    CHECK_THROWS_WITH_AS(validate(m, model), doctest::Contains("outside what a solid can have"),
                         lpm::Error);
    // Either side of each bound, by 0.1% in the speed (E = c^2 rho).
    const auto E_for = [&](double c) { return c * c * m.rho; };
    m.E = E_for(0.999 * kMaxWaveSpeed);
    CHECK_NOTHROW(validate(m, model));
    m.E = E_for(1.001 * kMaxWaveSpeed);
    CHECK_THROWS_AS(validate(m, model), lpm::Error);
    m.E = E_for(1.001 * kMinWaveSpeed);
    CHECK_NOTHROW(validate(m, model));
    m.E = E_for(0.999 * kMinWaveSpeed);
    CHECK_THROWS_AS(validate(m, model), lpm::Error);
    m.E = concrete(true).E;
  }
  CHECK(kMaxWaveSpeed == 299792458.0);
}

TEST_CASE("invalid materials are refused with a message naming the value") {
  CHECK_NOTHROW(validate(steel(true), Model::PlaneStress));
  CHECK_NOTHROW(validate(concrete(true), Model::ThreeD));
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    CAPTURE(to_string(model));
    // The constants that must be positive: a negative value is named, zero is refused too.
    const struct {
      const char* name;
      void (*set)(Material&, double);
      double negative;
      const char* named;
    } positive[] = {
        {"E", [](Material& m, double v) { m.E = v; }, -1234.5, "-1234.5"},
        {"rho", [](Material& m, double v) { m.rho = v; }, -7.25, "-7.25"},
        {"strength", [](Material& m, double v) { m.strength = v; }, -3.75, "-3.75"},
        {"fracture_energy", [](Material& m, double v) { m.fracture_energy = v; }, -2.125, "-2.125"},
    };
    for (const auto& constant : positive) {
      CAPTURE(constant.name);
      Material m = steel(true);
      constant.set(m, constant.negative);
      CHECK_THROWS_WITH_AS(validate(m, model), doctest::Contains(constant.named), lpm::Error);
      constant.set(m, 0.0);
      CHECK_THROWS_AS(validate(m, model), lpm::Error);
    }

    Material m = steel(true);
    m.E = std::nan("");
    CHECK_THROWS_AS(validate(m, model), lpm::Error);

    m = steel(true);
    m.nu = -1.0;  // -1 < nu in every model
    CHECK_THROWS_AS(validate(m, model), lpm::Error);
    m.nu = -1.5;
    CHECK_THROWS_WITH_AS(validate(m, model), doctest::Contains("-1.5"), lpm::Error);
  }
  // Plane strain and 3D need -1 < nu < 1/2 (Table 1's T and C diverge at 1/2). Plane stress
  // is finite up to nu < 1; whether 1/2 < nu < 1 is allowed is a choice (material.hpp says
  // yes, material.cpp says no), so only values outside both are checked here.
  CHECK_NOTHROW(validate(with_nu(steel(), 0.49), Model::PlaneStress));
  CHECK_THROWS_WITH_AS(validate(with_nu(steel(), 1.25), Model::PlaneStress),
                       doctest::Contains("1.25"), lpm::Error);
  CHECK_THROWS_WITH_AS(validate(with_nu(steel(), 0.5), Model::PlaneStrain),
                       doctest::Contains("0.5"), lpm::Error);
  CHECK_THROWS_WITH_AS(validate(with_nu(steel(), 0.6), Model::ThreeD), doctest::Contains("0.6"),
                       lpm::Error);
  CHECK_NOTHROW(validate(with_nu(steel(), 0.49), Model::ThreeD));
}

TEST_CASE("validate_band_cell: an l_ch that underflows is refused by name, not left to a NaN H_S") {
  // strength = 1e300 Pa: 2 G_f E / strength^2 is 0 in doubles; the band cell then gave
  // H_S = NaN and the message "H_S = -nan must be > 0".
  Material m = concrete(true);
  m.strength = 1e300;
  CHECK_THROWS_WITH(validate_band_cell(m, Model::PlaneStress, 1e-3),
                    doctest::Contains("is no length a lattice can resolve"));
  m.strength = 4.5e6;
  CHECK_NOTHROW(validate_band_cell(m, Model::PlaneStress, 1e-3));
}

}  // TEST_SUITE
