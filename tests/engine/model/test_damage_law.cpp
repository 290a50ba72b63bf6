// The exponential damage law, Eqs. 5-10 of the paper, and its limits (docs/theory.md §4).
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "engine/model/damage_law.hpp"
#include "engine/core/types.hpp"

using namespace lpm;

namespace {

struct Fracture {
  const char* name;
  double strength, fracture_energy, E;
  double max_length_mm;  // docs/theory.md §4, rounded to 3 significant figures
};
const Fracture kMaterials[] = {
    {"Kalthoff-Winkler", 1.9e9, 22130.0, 190e9, 2.33},
    {"branching", 4.5e6, 3.0, 32e9, 9.48},
    {"John-Shah", 8e6, 22.0, 28e9, 19.3},
    {"compact tension", 3.8e6, 65.0, 36e9, 324.0},
};

// Composite Simpson rule on [lo, hi] with n (even) intervals.
template <class F>
double simpson(F&& f, double lo, double hi, int n) {
  const double h = (hi - lo) / n;
  double sum = f(lo) + f(hi);
  for (int i = 1; i < n; ++i) sum += f(lo + i * h) * (i % 2 ? 4.0 : 2.0);
  return sum * h / 3.0;
}

}  // namespace

TEST_SUITE("damage_law") {

TEST_CASE("max_length reproduces l_ch of docs/theory.md §4 for the paper's materials") {
  for (const Fracture& m : kMaterials) {
    CAPTURE(m.name);
    const double lmax_mm = DamageLaw::max_length(m.strength, m.fracture_energy, m.E) * 1e3;
    // Tolerance: the table is rounded to 3 significant figures (19.25 mm prints as 19.3), so
    // the exact value is within half a unit of the last digit, plus a rounding hair.
    const double last_digit = std::pow(10.0, std::floor(std::log10(m.max_length_mm)) - 2);
    CHECK(std::abs(lmax_mm - m.max_length_mm) <= 0.5 * last_digit * (1 + 1e-9));
  }
}

TEST_CASE("H_S follows Eq. 10, and beta = 2 H_S / eps_U follows Eq. 9") {
  for (const Fracture& m : kMaterials) {
    CAPTURE(m.name);
    const double lmax = DamageLaw::max_length(m.strength, m.fracture_energy, m.E);
    for (double fraction : {0.01, 0.2, 0.5, 0.9}) {
      const double lstar = fraction * lmax;
      const DamageLaw law(m.strength, m.fracture_energy, m.E, lstar);
      const double Ht = m.strength * m.strength / (2 * m.fracture_energy * m.E);
      CHECK(law.H_S() == doctest::Approx(Ht * lstar / (1 - Ht * lstar)).epsilon(1e-13));
      CHECK(law.H_S() > 0.0);
      CHECK(law.strength() == m.strength);
      // Eq. 9 is the same relation written for beta; checking it ties Eq. 10 to Eq. 8.
      const double epsU = m.strength / m.E;
      const double beta = m.E * epsU * lstar / (m.fracture_energy - 0.5 * m.E * epsU * epsU * lstar);
      CHECK(2 * law.H_S() / epsU == doctest::Approx(beta).epsilon(1e-12));
    }
  }
}

TEST_CASE("the area under the 1D stress-strain curve is G_f / l* (Eq. 8)") {
  // sigma(eps) = (1 - D(E eps)) E eps (Eq. 7), integrated numerically to a strain where the
  // tail left out is below 1e-9 of the total. docs/theory.md §4: "< 0.1% numerically".
  for (const Fracture& m : kMaterials) {
    for (double Dp_mm : {0.0625, 0.25, 0.5, 1.0, 2.0}) {
      const double lstar = Dp_mm * 1e-3;
      if (lstar >= DamageLaw::max_length(m.strength, m.fracture_energy, m.E)) continue;
      CAPTURE(m.name);
      CAPTURE(Dp_mm);
      const DamageLaw law(m.strength, m.fracture_energy, m.E, lstar);
      const double epsU = m.strength / m.E;
      auto sigma = [&](double eps) { return (1.0 - law.damage(m.E * eps)) * m.E * eps; };
      // Past eps_U the curve decays as exp(-2 H_S (eps/eps_U - 1)); integrate to e^-25.
      const double eps_end = epsU * (1.0 + 25.0 / (2.0 * law.H_S()));
      const double area = simpson(sigma, 0.0, epsU, 2000) + simpson(sigma, epsU, eps_end, 200000);
      CHECK(area == doctest::Approx(m.fracture_energy / lstar).epsilon(1e-3));
    }
  }
}

TEST_CASE("D = 0 up to the strength, then grows monotonically towards 1 (Eq. 5)") {
  const Fracture& m = kMaterials[1];
  const DamageLaw law(m.strength, m.fracture_energy, m.E, 0.5e-3);
  const double sU = m.strength;
  for (double s : {-1e9, -sU, 0.0, 0.1 * sU, 0.5 * sU, 0.999999 * sU, sU}) CHECK(law.damage(s) == 0.0);
  CHECK(law.damage(sU * (1 + 1e-9)) > 0.0);
  double previous = 0.0;
  int not_monotone = 0, out_of_range = 0;
  for (int i = 0; i <= 20000; ++i) {
    const double r = i / 20000.0;
    const double s = sU * (1.0 + 50.0 * r * r);  // sigma_U to 51 sigma_U, dense near sigma_U
    const double D = law.damage(s);
    not_monotone += D < previous;
    out_of_range += !(D >= 0.0 && D < 1.0);
    previous = D;
  }
  CHECK(not_monotone == 0);
  CHECK(out_of_range == 0);
  CHECK(previous > 0.99);
  // Closed form of Eq. 5 at one point.
  const double s = 3.0 * sU;
  CHECK(law.damage(s) ==
        doctest::Approx(1 - (sU / s) * std::exp(-2 * law.H_S() * (s - sU) / sU)).epsilon(1e-14));
}

TEST_CASE("the chunked damage evaluation equals the scalar one") {
  const Fracture& m = kMaterials[0];
  const DamageLaw law(m.strength, m.fracture_energy, m.E, 0.5e-3);
  const Index n = 1000;  // not a multiple of the SIMD width, so the scalar tail runs too
  Arr sigma_t(n), D(n);
  for (Index i = 0; i < n; ++i) sigma_t[i] = m.strength * (0.5 + 0.01 * i);
  law.damage(sigma_t, D);
  // Tolerance: a vectorised exp may differ from std::exp by a few ulp; D = 1 - r exp(.)
  // then differs by a few 1e-16.
  for (Index i = 0; i < n; ++i) CHECK(std::abs(D[i] - law.damage(sigma_t[i])) <= 1e-14);
}

TEST_CASE("history_for inverts damage") {
  for (const Fracture& m : kMaterials) {
    CAPTURE(m.name);
    const DamageLaw law(m.strength, m.fracture_energy, m.E, 0.9e-3);
    CHECK(law.damage(law.history_for(0.0)) == 0.0);
    CHECK(law.history_for(0.0) <= m.strength);
    CHECK(std::isinf(law.history_for(1.0)));
    for (double D : {1e-6, 0.01, 0.3, 0.5, 0.9, 0.95, 0.999, 1 - 1e-9}) {
      CAPTURE(D);
      const double s = law.history_for(D);
      CHECK(s > m.strength);
      // The inverse of a smooth monotone function: recovered to round-off of D near 1.
      CHECK(law.damage(s) == doctest::Approx(D).epsilon(1e-12).scale(1.0));
    }
    for (double ratio : {1.001, 1.5, 4.0, 30.0}) {
      const double s = ratio * m.strength;
      const double D = law.damage(s);
      // Only where 1 - D is resolved: the inverse amplifies round-off of D by ~1/(1 - D).
      if (1.0 - D < 1e-4) continue;
      CHECK(law.history_for(D) == doctest::Approx(s).epsilon(1e-9));
    }
  }
}

TEST_CASE("an l* at or beyond the limit 2 G_f E / sigma_U^2 is refused, printing both") {
  const Fracture& m = kMaterials[0];  // Kalthoff-Winkler: limit 2.33 mm
  const double lmax = DamageLaw::max_length(m.strength, m.fracture_energy, m.E);
  const double lstar = 3e-3;
  CHECK_THROWS_WITH_AS(DamageLaw(m.strength, m.fracture_energy, m.E, lstar),
                       doctest::Contains(detail::concat(lstar).c_str()), lpm::Error);
  CHECK_THROWS_WITH_AS(DamageLaw(m.strength, m.fracture_energy, m.E, lstar),
                       doctest::Contains(detail::concat(lmax).c_str()), lpm::Error);
  CHECK_THROWS_AS(DamageLaw(m.strength, m.fracture_energy, m.E, lmax), lpm::Error);
  CHECK_NOTHROW(DamageLaw(m.strength, m.fracture_energy, m.E, 0.999 * lmax));
}

}  // TEST_SUITE
