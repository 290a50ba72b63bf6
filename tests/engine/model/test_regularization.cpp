// The regularisation of the damage law (engine/model/regularization.hpp, docs/theory.md §5).
#include <doctest/doctest.h>

#include <cmath>

#include "engine/model/regularization.hpp"
#include "engine/dynamics/simulation.hpp"
#include "../support.hpp"

using namespace lpm;

namespace {
// Dynamic-branching concrete (paper Section 3.2): l_ch = 2 G_f E / sigma_U^2 = 9.48 mm.
Material concrete() { return lpm::test::concrete(/*fracture=*/true); }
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
  CHECK_THROWS_WITH_AS(regularization_from_string("Energy"), doctest::Contains("'energy' or 'paper'"), Error);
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
  // models. The two solves differ by round-off only (measured 2e-15 relative over the ~400
  // steps of the path); 1e-12 leaves room for other compilers while catching any wrong
  // coefficient, which moves the ratio at the percent level.
  Material c = concrete();
  c.E = 36e9, c.nu = 0.18, c.strength = 3.8e6, c.fracture_energy = 65;  // compact tension
  BandCell tall;
  tall.rows = 64;
  CHECK(band_dissipation(c, Model::ThreeD, 1e-3, 0.01, tall).ratio ==
        doctest::Approx(0.96167166292972128).epsilon(1e-12));
  CHECK(band_dissipation(c, Model::ThreeD, 1e-3, 0.1, tall).ratio ==
        doctest::Approx(0.096925600709765539).epsilon(1e-12));
  Material steel = c;  // Kalthoff-Winkler steel
  steel.E = 190e9, steel.nu = 0.3, steel.strength = 1.9e9, steel.fracture_energy = 22130;
  CHECK(band_dissipation(steel, Model::PlaneStress, 1e-3, 0.5).ratio ==
        doctest::Approx(3.2341283845914242).epsilon(1e-12));
  CHECK(band_dissipation(steel, Model::PlaneStrain, 1e-3, 0.5).ratio ==
        doctest::Approx(2.7456198988847897).epsilon(1e-12));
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
  Simulation se(body(), SimulationOptions{});
  CHECK(se.regularization() == "energy");
  CHECK(se.H_S() == energy_consistent_H_S(m, Model::PlaneStress, a));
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

}  // TEST_SUITE
