// The H_S table over l_ch (docs/theory.md §10): its premise, that the band cell's H_S depends on
// the material through l_ch / Dp alone, and its interpolation error against the band cell
// itself between the nodes.
#include <doctest/doctest.h>

#include <cmath>

#include "engine/model/h_s_cache.hpp"
#include "engine/model/h_s_table.hpp"

using namespace lpm;

namespace {
Material branching_concrete() {
  Material m;
  m.E = 32e9;
  m.nu = 0.2;
  m.rho = 2450;
  m.strength = 3e6;
  m.fracture_energy = 3.0;
  return m;
}
}  // namespace

TEST_SUITE("h_s_table") {
  TEST_CASE("H_S depends on l_ch / Dp alone: another strength and G_f with the same l_ch") {
    Material a = branching_concrete(), b = a;
    b.strength = 2 * *a.strength;
    b.fracture_energy = 4 * *a.fracture_energy;  // the same l_ch = 2 G_f E / strength^2
    const double Ha = cached_energy_H_S(a, Model::PlaneStress, 0.5e-3);
    const double Hb = cached_energy_H_S(b, Model::PlaneStress, 0.5e-3);
    // The cell is the same dimensionless problem, up to the path's rounding.
    CHECK(Hb == doctest::Approx(Ha).epsilon(1e-9));
  }

  TEST_CASE("interpolation error between the nodes, against the band cell") {
    const Material m = branching_concrete();
    const double Dp = 0.5e-3;
    const double lch = 2 * *m.fracture_energy * m.E / (*m.strength * *m.strength);
    // A strength CoV of 10% over +-4 standard deviations spans about a factor 4 of l_ch.
    const double lo = lch / 2, hi = lch * 2;
    auto worst_error = [&](bool oriented, int nodes) {
      const HSTable table(m, Model::PlaneStress, Dp, lo, hi, oriented, nodes);
      double worst = 0;
      for (double f : {0.53, 0.71, 1.13, 1.61}) {
        Material p = m;
        p.strength = std::sqrt(2 * *m.fracture_energy * m.E / (f * lch));
        if (oriented) {
          const OrientedH_S direct = cached_oriented_H_S(p, Model::PlaneStress, Dp);
          const OrientedH_S t = table.oriented(f * lch);
          worst = std::max({worst, std::abs(t.axis / direct.axis - 1),
                            std::abs(t.diagonal / direct.diagonal - 1)});
        } else {
          worst = std::max(
              worst,
              std::abs(table.axis(f * lch) / cached_energy_H_S(p, Model::PlaneStress, Dp) - 1));
        }
      }
      MESSAGE(std::string(oriented ? "isotropic" : "energy"), ": ", table.nodes(), " nodes, worst ",
              "relative error ", worst);
      return worst;
    };
    for (bool oriented : {false, true}) {
      const double by_default = worst_error(oriented, 0), fine = worst_error(oriented, 12);
      const double coarse = worst_error(oriented, 2);
      // Each band cell's own H_S carries its path's error, 1e-4 between 400 and 800 path
      // points (docs/theory.md §5). The default table (6 nodes here) may add at most as much
      // again: 1.3e-4 measured, against 2e-5 with 12 nodes, which cost twice the set-up; a
      // straight line in the logs (2 nodes) misses by 1e-2.
      CHECK(by_default < 2e-4);
      CHECK(fine < by_default);
      CHECK(coarse > 2 * by_default);
    }
  }

}  // TEST_SUITE
