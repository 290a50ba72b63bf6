// The regularisation of the damage law (engine/model/regularization.hpp, docs/theory.md §5).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "../support.hpp"
#include "engine/core/interrupt.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/model/band_cell.hpp"
#include "engine/model/h_s_cache.hpp"
#include "engine/model/regularization.hpp"

using namespace lpm;

namespace {
// Dynamic-branching concrete (paper Section 3.2): l_ch = 2 G_f E / sigma_U^2 = 9.48 mm.
Material concrete() { return lpm::test::concrete(/*fracture=*/true); }

// The band's damage profile, the rows with D > 1e-3 in order, as "0.31 1.00 ...".
std::string profile(const BandResult& r) {
  std::string out;
  char buf[16];
  for (double d : r.damage)
    if (d > 1e-3) {
      std::snprintf(buf, sizeof buf, "%s%.2f", out.empty() ? "" : " ", d);
      out += buf;
    }
  return out;
}

// The band between two rows and the band with centred_rows (1: on one row, 0: free of the
// mirror) in 24 rows of the branching concrete at 0.5 mm, H_S = 0.1768 (the axis value).
std::pair<BandResult, BandResult> symmetric_band_and(const std::array<int, 3>& normal,
                                                     int centred_rows) {
  const Material m = concrete();
  BandCell between, other;
  between.normal = other.normal = normal;
  between.rows = other.rows = 24;
  other.centred_rows = centred_rows;
  return {band_dissipation(m, Model::PlaneStress, 0.5e-3, 0.1768, between),
          band_dissipation(m, Model::PlaneStress, 0.5e-3, 0.1768, other)};
}

// The branching concrete with Poisson's ratio nu and the strength that makes
// l_ch / Dp = slender at Dp = 1 mm (l_ch = 2 G_f E / sigma_U^2).
Material concrete_with(double nu, double slender) {
  Material m = concrete();
  m.nu = nu;
  m.strength = std::sqrt(2 * *m.fracture_energy * m.E / (slender * 1e-3));
  return m;
}
}  // namespace

TEST_SUITE("regularization") {

TEST_CASE("Eq. 10 and its inverse") {
  const Material m = concrete();
  for (double lstar : {0.5e-3, 2e-3, 9e-3}) {
    const double H = H_S_from_lstar(*m.strength, *m.fracture_energy, m.E, lstar);
    CHECK(lstar_from_H_S(*m.strength, *m.fracture_energy, m.E, H) == doctest::Approx(lstar).epsilon(1e-13));
  }
  CHECK(regularization_from_string("energy") == Regularization::Energy);
  CHECK(regularization_from_string("paper") == Regularization::Paper);
  CHECK(regularization_from_string("isotropic") == Regularization::Isotropic);
  CHECK(to_string(Regularization::Isotropic) == "isotropic");
  CHECK_THROWS_WITH_AS(regularization_from_string("Energy"),
                       doctest::Contains("'energy', 'isotropic' or 'paper'"), Error);
}

TEST_CASE("band cell: the paper's l* = Dp dissipates about 3 G_f, converged in the cell and the path") {
  // The 1D chain with the same rules gives 2.9-3.7 G_f at l* = Dp (the localised bond layer
  // damages both its particles, D_IJ = (D_I + D_J)/2); the pulled strips of the team's
  // measurements gave 2.88 (branching concrete, Dp = 0.5 mm) and 2.94 (John-Shah concrete,
  // 1 mm). The cell must land in that range, and its discretisation must not matter: a cell
  // twice as tall and a path twice as fine move the ratio by < 0.5% (measured 0.07%).
  const Material m = concrete();
  const double a = 0.5e-3;
  const double H = H_S_from_lstar(*m.strength, *m.fracture_energy, m.E, a);
  const BandResult r = band_dissipation(m, Model::PlaneStress, a, H);
  CHECK(r.converged);
  CHECK(r.ratio > 2.5);
  CHECK(r.ratio < 3.5);
  BandCell fine;
  fine.rows = 32;
  fine.path_points = 800;
  const BandResult rf = band_dissipation(m, Model::PlaneStress, a, H, fine);
  CHECK(rf.ratio == doctest::Approx(r.ratio).epsilon(5e-3));
  // Slower softening (smaller H_S) dissipates more; a faster one less.
  CHECK(band_dissipation(m, Model::PlaneStress, a, 2 * H).ratio < r.ratio);
}

TEST_CASE("band cell: the O(R) solve of the equilibrium gives the dense LU's dissipation") {
  // The cell's equilibrium is solved as a bordered tridiagonal system (two Thomas sweeps).
  // Reference: the dissipation the same cell gave with a dense partial-pivot LU of the whole
  // bordered system (lpm at commit 1ef52b8), for a slender 3D cell (64 rows) and both plane
  // models. Where every step's Newton iteration converges (residual ~1e-12) the two solves
  // differ by round-off only (measured 2e-15 relative over the ~400 steps of the path);
  // 1e-12 leaves room for that while catching any wrong coefficient, which moves the ratio at
  // the percent level. But a step may end short of that: without fused multiply-adds (GCC at
  // -O1, or -ffp-contract=off) the 3D cells' iteration stalls at one step after its 100
  // iterations at a residual ~3e-4, which band_dissipation accepts (BandResult::converged:
  // worst_residual <= 1e-2), and the ratios move by 1.2e-6 and 4e-8. A step's histories, and
  // so its share of the dissipation, are only that accurate (relative), so the bound adds
  // the worst accepted residual.
  auto matches = [](const BandResult& r, double reference) {
    CHECK(r.converged);
    CHECK(std::abs(r.ratio / reference - 1) <= 1e-12 + r.worst_residual);
  };
  Material c = concrete();
  c.E = 36e9, c.nu = 0.18, c.strength = 3.8e6, c.fracture_energy = 65;  // compact tension
  BandCell tall;
  tall.rows = 64;
  matches(band_dissipation(c, Model::ThreeD, 1e-3, 0.01, tall), 0.96167166292972128);
  matches(band_dissipation(c, Model::ThreeD, 1e-3, 0.1, tall), 0.096925600709765539);
  Material steel = c;  // Kalthoff-Winkler steel
  steel.E = 190e9, steel.nu = 0.3, steel.strength = 1.9e9, steel.fracture_energy = 22130;
  matches(band_dissipation(steel, Model::PlaneStress, 1e-3, 0.5), 3.2341283845914242);
  matches(band_dissipation(steel, Model::PlaneStrain, 1e-3, 0.5), 2.7456198988847897);
}

TEST_CASE("energy-consistent H_S: the band dissipates G_f, in every model") {
  const Material m = concrete();
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    for (double a : {1e-3, 0.5e-3}) {
      const double H = energy_consistent_H_S(m, model, a);
      const BandResult r = band_dissipation(m, model, a, H);
      INFO(to_string(model) << " Dp = " << a << ": H_S = " << H);
      CHECK(r.localised);
      CHECK(r.ratio == doctest::Approx(1.0).epsilon(1e-4));  // the solver's tolerance
      // l* in Dp: 2-4 (the 1D chain gives 2.5-3.5 for l_ch/Dp = 4.7-100)
      const double f = lstar_from_H_S(*m.strength, *m.fracture_energy, m.E, H) / a;
      CHECK(f > 2.0);
      CHECK(f < 4.0);
    }
  }
}

TEST_CASE("energy-consistent H_S: an l_ch too small for the lattice is refused, naming both lengths") {
  Material m = concrete();
  m.fracture_energy = 3e-3;  // l_ch = 9.5 um against Dp = 1 mm
  CHECK_THROWS_WITH_AS(energy_consistent_H_S(m, Model::PlaneStress, 1e-3),
                       doctest::Contains("l_ch = 2 Gf E / strength^2 = 9.48"), Error);
  CHECK_THROWS_WITH_AS(energy_consistent_H_S(m, Model::PlaneStress, 1e-3),
                       doctest::Contains("Dp = 0.001"), Error);
}

TEST_CASE(
    "isotropic: a lattice too coarse for the diagonal alone takes the axis value there, named") {
  // Plane stress at nu = 0.2: the axis cell has an H_S from l_ch / Dp = 0.129 on, the
  // diagonal cell from 0.145 (tools/regularization_limits.lua, docs/theory.md §5). Between
  // them the diagonal takes the axis value and says so; below, the axis refuses as "energy".
  const Material m = concrete_with(0.2, 0.137);
  const OrientedH_S r = cached_oriented_H_S(m, Model::PlaneStress, 1e-3);
  CHECK(r.axis == energy_consistent_H_S(m, Model::PlaneStress, 1e-3));
  CHECK(r.diagonal == r.axis);
  CHECK(r.fallback == "the diagonal: even a brittle drop dissipates more than G_f there");
  CHECK_THROWS_AS(cached_oriented_H_S(concrete_with(0.2, 0.12), Model::PlaneStress, 1e-3), Error);
  // Above both limits: each orientation its own value, nothing named.
  const OrientedH_S fine = cached_oriented_H_S(concrete_with(0.2, 0.16), Model::PlaneStress, 1e-3);
  CHECK(fine.fallback.empty());
  CHECK(fine.diagonal != fine.axis);
}

TEST_CASE("band cell: a step that converges at no size is taken, not halved without end") {
  // Plane strain at nu = 0.4999: from the first damaged step on, the histories stall at a
  // residual of about 1e-3, at every step size. Each halving then left the rest of the step
  // to be halved again, towards the last opening: the path never ended (30000 steps and
  // growing after 20 s). Now the halvings are counted over the path and, past the budget,
  // a step is kept as it converged; the result then does not pass for a band's
  // dissipation (here it is not even finite, which the calibration refuses).
  const Material m = concrete_with(0.4999, 9.48);
  const BandResult r = band_dissipation(m, Model::PlaneStrain, 1e-3, 0.27);
  CHECK(r.halved == kBandHalvings);
  CHECK(r.worst_residual > 1e-4);
  CHECK_FALSE((r.converged && std::isfinite(r.ratio)));
}

TEST_CASE("energy-consistent H_S: the supported range of nu, both ends, in every model") {
  // Just inside each end (at the benchmarks' l_ch / Dp ~ 10) the calibration ends with a
  // band that dissipates G_f; just outside it is refused up front, naming nu and what to
  // give instead. Past the ends the band cell's history iteration stalls or its band stops
  // localising (docs/theory.md §5, "Supported inputs").
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    const BandCellRange range = band_cell_range(model);
    for (double nu : {range.nu_min, range.nu_max}) {
      INFO(to_string(model) << " nu = " << nu);
      const Material m = concrete_with(nu, 9.48);
      const double H = energy_consistent_H_S(m, model, 1e-3);
      CHECK(band_dissipation(m, model, 1e-3, H).ratio == doctest::Approx(1.0).epsilon(1e-4));
    }
    const double below = range.nu_min - 0.01;
    CHECK_THROWS_WITH_AS(energy_consistent_H_S(concrete_with(below, 9.48), model, 1e-3),
                         doctest::Contains("not nu = -0.81"), Error);
    if (range.nu_max < 0.5) {
      CHECK_THROWS_WITH_AS(energy_consistent_H_S(concrete_with(range.nu_max + 0.01, 9.48), model, 1e-3),
                           doctest::Contains("regularization = 'paper'"), Error);
    } else {  // plane stress: to the material's own limit, nu = 1/2
      CHECK_THROWS_WITH_AS(validate(concrete_with(0.5000001, 9.48), model), doctest::Contains("nu = 0.5"),
                           Error);
    }
  }
}

TEST_CASE("energy-consistent H_S: the supported range of l_ch / Dp, both ends") {
  // The lower end is the lattice's, and depends on nu: where even a brittle drop dissipates
  // more than G_f no H_S fits (at nu = -0.8: l_ch / Dp = 9.48 fits, in the test above, and
  // 2.5 is refused). The upper end, 1000, ends in bounded time (0.4 s at nu = 0.2, 8-23 s at
  // the ends of the nu ranges); past it those ends were not measured (l_ch / Dp = 2133 never
  // finished set-up before the halvings were bounded), and it is refused up front, naming
  // l_ch / Dp.
  CHECK_THROWS_WITH_AS(energy_consistent_H_S(concrete_with(-0.8, 2.5), Model::PlaneStress, 1e-3),
                       doctest::Contains("too small for the lattice spacing"), Error);
  const BandCellRange range = band_cell_range(Model::PlaneStress);
  const Material m = concrete_with(0.2, range.max_slenderness);
  // (It returns only an H_S whose band cell, of the rows it chose, dissipates G_f to 1e-4.)
  CHECK(energy_consistent_H_S(m, Model::PlaneStress, 1e-3) > 0);
  CHECK_THROWS_WITH_AS(energy_consistent_H_S(concrete_with(0.2, 1.01 * range.max_slenderness),
                                             Model::PlaneStress, 1e-3),
                       doctest::Contains("not l_ch / Dp = 1010"), Error);
}

TEST_CASE("energy-consistent H_S: an interrupt request stops the calibration") {
  // The scripting layer's SIGINT handler sets the request; the calibration polls it at
  // every evaluation and step of the band cell's path.
  set_interrupt_requested(true);
  CHECK_THROWS_WITH_AS(energy_consistent_H_S(concrete(), Model::PlaneStress, 1e-3),
                       doctest::Contains("interrupted during the band cell"), Interrupted);
  set_interrupt_requested(false);
  CHECK(std::isfinite(energy_consistent_H_S(concrete(), Model::PlaneStress, 1e-3)));
}

TEST_CASE("simulation: regularization selects H_S; paper keeps l* = lstar_factor x Dp bit for bit") {
  const Material m = concrete();
  const double a = 1e-3;
  auto body = [&] { return lpm::test::block_body(Model::PlaneStress, m, a, 6, 5); };
  SimulationOptions paper;
  paper.regularization = Regularization::Paper;
  Simulation sp(body(), paper);
  // The paper's rule exactly as before: the same constructor, l* = 1 x Dp.
  CHECK(sp.damage_law()->H_S() == DamageLaw(*m.strength, *m.fracture_energy, m.E, a).H_S());
  CHECK(sp.regularization() == "paper");
  CHECK(sp.lstar() == doctest::Approx(a).epsilon(1e-12));
  SimulationOptions axis;
  axis.regularization = Regularization::Energy;
  Simulation se(body(), axis);
  CHECK(se.regularization() == "energy");
  CHECK(se.H_S() == energy_consistent_H_S(m, Model::PlaneStress, a));
  // The default is "isotropic", whose axis value is "energy"'s.
  Simulation si(body(), SimulationOptions{});
  CHECK(si.regularization() == "isotropic");
  CHECK(si.H_S() == se.H_S());
  CHECK(si.H_S_diagonal() > si.H_S());
  SimulationOptions given;
  given.lstar = 2e-3;
  Simulation sl(body(), given);
  CHECK(sl.regularization() == "lstar");
  CHECK(sl.lstar() == doctest::Approx(2e-3).epsilon(1e-12));
  given.lstar.reset();
  given.H_S = 0.25;
  Simulation sh(body(), given);
  CHECK(sh.regularization() == "H_S");
  CHECK(sh.H_S() == 0.25);
  given.lstar = 2e-3;
  CHECK_THROWS_WITH_AS(Simulation(body(), given), doctest::Contains("not both"), Error);
}

TEST_CASE("oriented band cell: undamaged, Hooke's law across the band at 0 and 45 degrees, 2D and 3D") {
  // At D = 0 the far field is uniform: every gap opens by w, the strain across the band is
  // w / h with h = a / |N| the plane spacing, and the stress is uniaxial (its lateral strain is
  // the far field's), sigma = E w / h in plane stress and 3D, E / (1 - nu^2) w / h in plane
  // strain (Table 1 is exact for affine fields, docs/theory.md §3). Every particle's largest
  // principal stress must be that sigma; round-off only (1e-12).
  const Material m = concrete();
  const double a = 1e-3, w = 1e-7;
  struct Case {
    Model model;
    std::array<int, 3> normal;
  };
  for (const Case& c : {Case{Model::PlaneStress, {0, 1, 0}}, Case{Model::PlaneStress, {1, 1, 0}},
                        Case{Model::PlaneStrain, {1, -1, 0}}, Case{Model::ThreeD, {0, 0, 1}},
                        Case{Model::ThreeD, {1, 1, 0}}, Case{Model::ThreeD, {1, 1, 1}}}) {
    auto cell = oriented_band_cell(m, c.model, a, c.normal, 24);
    cell->solve(Eigen::VectorXd::Zero(24), 11, w);
    const double nn = std::sqrt(double(c.normal[0] * c.normal[0] + c.normal[1] * c.normal[1] +
                                       c.normal[2] * c.normal[2]));
    const double modulus = c.model == Model::PlaneStrain ? m.E / (1 - m.nu * m.nu) : m.E;
    const double sigma = modulus * w * nn / a;
    INFO(to_string(c.model) << " normal " << c.normal[0] << c.normal[1] << c.normal[2]);
    for (int p = 0; p < 24; ++p) CHECK(cell->sigma1()[p] == doctest::Approx(sigma).epsilon(1e-12));
  }
  CHECK_THROWS_WITH_AS(oriented_band_cell(m, Model::PlaneStress, a, {1, 2, 0}, 24),
                       doctest::Contains("not a symmetric orientation"), Error);
  CHECK_THROWS_WITH_AS(oriented_band_cell(m, Model::PlaneStress, a, {1, 1, 1}, 24),
                       doctest::Contains("not a symmetric orientation"), Error);
}

TEST_CASE("oriented band cell along an axis: the axis cell's dissipation, 2D and 3D") {
  // The oriented cell (dense solve, bonds by plane span, principal values of the full Eq. 18
  // tensor) and the axis cell (bordered tridiagonal solve, normal components) are two
  // implementations of one cell when the normal is an axis. They differ by round-off, which
  // the path's discrete choices amplify to about 1e-7 (docs/theory.md §5): 1e-6 relative.
  const Material m = concrete();
  BandCell axis;
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    BandCell generic;
    generic.normal = model == Model::ThreeD ? std::array<int, 3>{0, 0, 1} : std::array<int, 3>{0, 1, 0};
    const double ra = band_dissipation(m, model, 0.5e-3, 0.2, axis).ratio;
    const double rg = band_dissipation(m, model, 0.5e-3, 0.2, generic).ratio;
    INFO(to_string(model));
    CHECK(rg == doctest::Approx(ra).epsilon(1e-6));
  }
}

TEST_CASE("diagonal band cell: converged in rows and path points; its H_S makes it dissipate G_f") {
  // Branching concrete at 0.5 mm (l_ch / Dp = 19), plane stress: with the axis H_S the
  // diagonal band dissipates about 1.5 G_f (docs/theory.md §5). Rows 16, 24 and 48 agree to
  // 1e-6 (the band is 5 planes of a / sqrt 2 wide), 400 and 800 path points to 1e-4.
  const Material m = concrete();
  const double a = 0.5e-3;
  const double H0 = energy_consistent_H_S(m, Model::PlaneStress, a);
  BandCell d;
  d.normal = {1, 1, 0};
  d.rows = 24;
  const BandResult r = band_dissipation(m, Model::PlaneStress, a, H0, d);
  CHECK(r.localised);
  CHECK(r.converged);
  CHECK(r.ratio > 1.3);
  for (int rows : {16, 48}) {
    BandCell c = d;
    c.rows = rows;
    CHECK(band_dissipation(m, Model::PlaneStress, a, H0, c).ratio == doctest::Approx(r.ratio).epsilon(1e-5));
  }
  BandCell fine = d;
  fine.path_points = 800;
  CHECK(band_dissipation(m, Model::PlaneStress, a, H0, fine).ratio == doctest::Approx(r.ratio).epsilon(2e-4));
  const double H45 = energy_consistent_H_S_oriented(m, Model::PlaneStress, a, {1, 1, 0});
  CHECK(H45 > H0);
  CHECK(band_dissipation(m, Model::PlaneStress, a, H45, d).ratio == doctest::Approx(1.0).epsilon(1e-4));
}

TEST_CASE("band cell on one row: symmetric about it, and more dissipative than the band between two rows") {
  // The two symmetric modes of a straight band (docs/theory.md §5): centred between two rows
  // (the calibration's) or on one row. The second must keep its damage profile mirrored about
  // its row (exactly: the path is symmetrised) and, damaging one more row, dissipate more on
  // the axis and on the diagonal (measured 1.46 and 2.10 against 1.00 and 1.49 at H_S = 0.177).
  for (std::array<int, 3> normal : {std::array<int, 3>{0, 0, 0}, std::array<int, 3>{1, 1, 0}}) {
    const auto [rb, ro] = symmetric_band_and(normal, /*centred_rows=*/1);
    CHECK(ro.localised);
    CHECK(ro.ratio > 1.2 * rb.ratio);
    const int band = 24 / 2 - 1;
    for (int k = 1; k < band; ++k) CHECK(ro.damage[band - k] == ro.damage[band + k]);
    CHECK(ro.damage[band] > 0.99);
  }
}

TEST_CASE(
    "band cell free of the mirror: it grows to one side and dissipates what the symmetric band "
    "does") {
  // The diagnostic centred_rows = 0 (docs/theory.md §5): no symmetry imposed, the two central
  // rows seeded unequally. Along the diagonal the band grows to one side, as the rotated
  // strips' band does (0.66, 1, 1, 1, 1 across planes at this H_S, W = 160), yet its
  // dissipation is the
  // symmetric band's (measured 1.4924 against 1.4917 at H_S = 0.177; on the axis 1.0004
  // against 0.9999): its lopsidedness is not what makes the strips dissipate 1.69. 2e-3 is
  // twice the measured difference, well below the 0.2 that separates the strips from the cell.
  const Material m = concrete();
  const double a = 0.5e-3, H = 0.1768;
  for (std::array<int, 3> normal : {std::array<int, 3>{0, 0, 0}, std::array<int, 3>{1, 1, 0}}) {
    const auto [rb, rf] = symmetric_band_and(normal, /*centred_rows=*/0);
    // The ratios and profiles docs/theory.md §5 quotes (test_engine -tc="band cell free*" -s).
    MESSAGE("normal ", normal[0], normal[1], ": symmetric ", rb.ratio, " (", profile(rb),
            "), free ", rf.ratio, " (", profile(rf), ")");
    CHECK(rf.localised);
    CHECK(rf.converged);
    CHECK(rf.ratio == doctest::Approx(rb.ratio).epsilon(2e-3));
    if (normal[0] != 0) {
      // Rows band - 2 and band + 3 are mirrors about the symmetric band's centre (0.38 each
      // there); free, the band takes 0.47 on one side and 0.30 on the other.
      const int band = 24 / 2 - 1;
      CHECK(std::abs(rf.damage[band - 2] - rf.damage[band + 3]) > 0.05);
    }
  }
  BandCell diagonal;
  diagonal.normal = {1, 1, 0};
  diagonal.rows = 24;
  const double H45 = energy_consistent_H_S_oriented(m, Model::PlaneStress, a, {1, 1, 0});
  const BandResult r45 = band_dissipation(m, Model::PlaneStress, a, H45, diagonal);
  MESSAGE("diagonal at H_S(45) = ", H45, ": ", r45.ratio, " (", profile(r45), ")");
  // The calibration's own promise (energy_consistent_H_S: 1e-4), in a cell of 24 planes.
  CHECK(r45.localised);
  CHECK(r45.converged);
  CHECK(r45.ratio == doctest::Approx(1.0).epsilon(2e-4));
  BandCell bad;
  bad.centred_rows = 3;
  CHECK_THROWS_WITH_AS(band_dissipation(m, Model::PlaneStress, a, H, bad),
                       doctest::Contains("centred_rows = 3 must be 0, 1 or 2"), lpm::Error);
}

TEST_CASE("a band that reaches the cell's farthest rows ends its path there, not localised") {
  // The compact-tension concrete (l_ch/Dp = 162 at 2 mm) with the slow softening the diagonal
  // root tries first: in 32 planes the damage spreads to the farthest ones, and the path ends
  // at its first step with damage there (docs/theory.md §5), where the rest of the path would
  // have softened every plane (band_rows = 32, every step at the iteration limit). In twice
  // the planes the same band localises.
  Material m = concrete();
  m.E = 36e9;
  m.nu = 0.18;
  m.strength = 3.8e6;
  m.fracture_energy = 65.0;
  const double a = 2e-3, H = 0.0125;
  BandCell cell;
  cell.normal = {1, 1, 0};
  cell.rows = 32;
  const BandResult r = band_dissipation(m, Model::PlaneStress, a, H, cell);
  CHECK_FALSE(r.localised);
  CHECK(std::max(r.damage.front(), r.damage.back()) >= 1e-3);
  CHECK(r.band_rows < 0.5 * cell.rows);
  cell.rows = 64;
  const BandResult wide = band_dissipation(m, Model::PlaneStress, a, H, cell);
  CHECK(wide.localised);
  CHECK(wide.converged);
}

}  // TEST_SUITE
