// Random fields (docs/theory.md §10): the Gaussian field's moments and correlation against the
// requested kernel, the marginal transforms against their closed forms, and the field's
// independence of numbering, bands and removals.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "engine/model/lattice.hpp"
#include "engine/model/random_field.hpp"

using namespace lpm;

namespace {

double rho(RandomField::Kernel k, double r_over_l) {
  return k == RandomField::Kernel::Gaussian ? std::exp(-r_over_l * r_over_l) : std::exp(-r_over_l);
}

// The estimators of one sample on an n^dim grid: mean, variance (1/(N-1)) and the
// correlation at lag h cells along every axis, rho^(h) = mean over the pairs of
// (g_i - m)(g_(i+h) - m) / variance.
struct Estimates {
  double mean = 0, variance = 0;
  std::vector<double> rho;
};
Estimates estimate(const Arr& g, int dim, Index n, const std::vector<Index>& lags) {
  Estimates e;
  const Index N = g.size();
  e.mean = g.mean();
  e.variance = (g - e.mean).square().sum() / double(N - 1);
  for (Index h : lags) {
    double sum = 0;
    Index pairs = 0;
    Index stride = 1;
    for (int a = 0; a < dim; ++a, stride *= n) {
      for (Index q = 0; q < N; ++q) {
        const Index c = (q / stride) % n;
        if (c + h >= n) continue;
        sum += (g[q] - e.mean) * (g[q + h * stride] - e.mean);
        ++pairs;
      }
    }
    e.rho.push_back(sum / double(pairs) / e.variance);
  }
  return e;
}

// Var(sample mean) / sigma^2 = (1/N^2) sum_ij rho(r_ij), the bias that subtracting the sample
// mean puts in the variance and the correlations: E[rho^(h)] ~ (rho(h) - b) / (1 - b).
double mean_bias(RandomField::Kernel k, int dim, Index n, double l) {
  double s = 0;
  const Index reach = std::min<Index>(n - 1, Index(40 * l) + 1);
  for (Index dz = -(dim == 3 ? reach : 0); dz <= (dim == 3 ? reach : 0); ++dz)
    for (Index dy = -reach; dy <= reach; ++dy)
      for (Index dx = -reach; dx <= reach; ++dx) {
        const double w = double(n - std::abs(dx)) * double(n - std::abs(dy)) *
                         (dim == 3 ? double(n - std::abs(dz)) : 1.0);
        s += w * rho(k, std::sqrt(double(dx * dx + dy * dy + dz * dz)) / l);
      }
  const double N = std::pow(double(n), dim);
  return s / (N * N);
}

// Over `seeds` independent fields: each estimator's mean against its expectation, within 4
// standard errors of that mean (the seeds' own spread / sqrt(seeds)): a wrong kernel, a wrong
// variance or correlated seeds miss by tens of standard errors (rho at l/2 is 0.78 for the
// Gaussian kernel, 0.61 for the exponential; at 2l 0.018 against 0.135).
void check_statistics(RandomField::Kernel kernel, int dim, Index n, double l_cells, int seeds) {
  RandomField f;
  f.kernel = kernel;
  f.mean = 1;
  f.correlation_length = l_cells * 1e-3;
  const std::vector<double> lags_l = {0.5, 1.0, 2.0};
  std::vector<Index> lags;
  for (double x : lags_l) lags.push_back(Index(std::lround(x * l_cells)));
  std::vector<Estimates> all;
  for (int s = 0; s < seeds; ++s) {
    f.seed = 1000 + s;
    all.push_back(
        estimate(standard_gaussian_cells(f, dim, 1e-3, {n, n, dim == 3 ? n : 1}), dim, n, lags));
  }
  auto check = [&](const char* what, double expected, auto get) {
    double m = 0, m2 = 0;
    for (const auto& e : all) m += get(e);
    m /= seeds;
    for (const auto& e : all) m2 += (get(e) - m) * (get(e) - m);
    const double se = std::sqrt(m2 / (seeds - 1) / seeds);
    INFO(what, ": ", m, " expected ", expected, " (standard error ", se, ")");
    CHECK(std::abs(m - expected) <= 4 * se);
  };
  const double b = mean_bias(kernel, dim, n, l_cells);
  check("mean", 0.0, [](const Estimates& e) { return e.mean; });
  check("variance", 1.0 - b, [](const Estimates& e) { return e.variance; });
  for (std::size_t k = 0; k < lags.size(); ++k) {
    const double expected = (rho(kernel, double(lags[k]) / l_cells) - b) / (1 - b);
    check("rho at lag", expected, [k](const Estimates& e) { return e.rho[k]; });
  }
}

}  // namespace

TEST_SUITE("random_field") {
  TEST_CASE("Gaussian fields: mean, variance and correlation at l/2, l, 2l as requested") {
    SUBCASE("2D, Gaussian kernel, l = 4 cells") {
      check_statistics(RandomField::Kernel::Gaussian, 2, 160, 4, 24);
    }
    SUBCASE("2D, exponential kernel, l = 4 cells") {
      check_statistics(RandomField::Kernel::Exponential, 2, 160, 4, 24);
    }
    SUBCASE("2D, Gaussian kernel, l = 16 cells (the torus grows past negative eigenvalues)") {
      check_statistics(RandomField::Kernel::Gaussian, 2, 128, 16, 24);
    }
    SUBCASE("3D, Gaussian kernel, l = 3 cells") {
      check_statistics(RandomField::Kernel::Gaussian, 3, 40, 3, 12);
    }
    SUBCASE("3D, exponential kernel, l = 2 cells") {
      check_statistics(RandomField::Kernel::Exponential, 3, 40, 2, 12);
    }
  }

  TEST_CASE("correlation_length = 0: independent standard normals per cell") {
    RandomField f;
    f.mean = 1;
    const Arr g = standard_gaussian_cells(f, 2, 1e-3, {400, 400, 1});
    const Estimates e = estimate(g, 2, 400, {1, 2});
    const double N = double(g.size());
    // Standard errors of an independent sample: 1/sqrt N for the mean and a correlation,
    // sqrt(2/N) for the variance.
    CHECK(std::abs(e.mean) < 4 / std::sqrt(N));
    CHECK(std::abs(e.variance - 1) < 4 * std::sqrt(2 / N));
    CHECK(std::abs(e.rho[0]) < 4 / std::sqrt(N / 2));
    CHECK(std::abs(e.rho[1]) < 4 / std::sqrt(N / 2));
  }

  TEST_CASE("marginal transforms: closed forms at g = 0 and g = 1, and the sample moments") {
    RandomField f;
    f.mean = 3e6;
    f.cov = 0.1;
    SUBCASE("normal") {
      f.marginal = RandomField::Marginal::Normal;
      CHECK(marginal_value(f, 0) == doctest::Approx(3e6).epsilon(1e-15));
      CHECK(marginal_value(f, 1) == doctest::Approx(3.3e6).epsilon(1e-15));
    }
    SUBCASE("lognormal: median mean / sqrt(1 + cov^2)") {
      f.marginal = RandomField::Marginal::Lognormal;
      CHECK(marginal_value(f, 0) == doctest::Approx(3e6 / std::sqrt(1.01)).epsilon(1e-14));
      const double s = std::sqrt(std::log(1.01));
      CHECK(marginal_value(f, 1) ==
            doctest::Approx(3e6 / std::sqrt(1.01) * std::exp(s)).epsilon(1e-14));
    }
    SUBCASE("weibull: median lambda (ln 2)^(1/m), lambda = mean / Gamma(1 + 1/m)") {
      f.marginal = RandomField::Marginal::Weibull;
      f.cov = 0;
      f.weibull_modulus = 10;
      const double lambda = 3e6 / std::tgamma(1.1);
      CHECK(marginal_value(f, 0) ==
            doctest::Approx(lambda * std::pow(std::log(2.0), 0.1)).epsilon(1e-14));
      // g = 1: survival 1 - Phi(1) = 0.15865525393145707
      CHECK(marginal_value(f, 1) ==
            doctest::Approx(lambda * std::pow(-std::log(0.15865525393145707), 0.1)).epsilon(1e-12));
      // The modulus whose CoV is m = 10's: back to 10.
      RandomField g = f;
      g.weibull_modulus = 0;
      g.cov = std::sqrt(std::tgamma(1.2) / std::pow(std::tgamma(1.1), 2) - 1);
      CHECK(weibull_modulus(g) == doctest::Approx(10).epsilon(1e-9));
    }
    // Independent values: the sample mean and CoV of 160000 values. The standard error of the
    // mean is CoV/sqrt(N) = 2.5e-4 of the mean, that of the sample CoV below 0.3% of it for
    // these three laws (kurtosis under 4.5): 1e-3 and 1.5% are 4 and 5 of them.
    for (auto marginal : {RandomField::Marginal::Normal, RandomField::Marginal::Lognormal,
                          RandomField::Marginal::Weibull}) {
      RandomField h;
      h.mean = 2.0;
      h.marginal = marginal;
      if (marginal == RandomField::Marginal::Weibull)
        h.weibull_modulus = 8;
      else
        h.cov = 0.1;
      const double cov = marginal == RandomField::Marginal::Weibull
                             ? std::sqrt(std::tgamma(1.25) / std::pow(std::tgamma(1.125), 2) - 1)
                             : 0.1;
      Lattice lattice(2, 1e-3, {0, 0, 0.4, 0.4});
      const Arr x = sample(h, lattice, 1e-6);
      const double m = x.mean(), sd = std::sqrt((x - m).square().sum() / double(x.size() - 1));
      INFO(to_string(marginal), ": mean ", m, ", cov ", sd / m, " against ", cov);
      CHECK(std::abs(m / 2.0 - 1) < 1e-3);
      CHECK(std::abs(sd / m / cov - 1) < 0.015);
    }
  }

  TEST_CASE("the field is a function of position: numbering, bands and removals do not change it") {
    RandomField f;
    f.mean = 1;
    f.cov = 0.2;
    f.marginal = RandomField::Marginal::Lognormal;
    f.correlation_length = 3e-3;
    f.seed = 42;
    const std::vector<double> box = {0, 0, 0, 0.03, 0.02, 0.01};
    Lattice a(3, 1e-3, box);
    Lattice b(3, 1e-3, box, /*slowest=*/0);
    const Arr va = sample(f, a, 1e-9), vb = sample(f, b, 1e-9);
    auto at = [](const Lattice& l, const Arr& v, const double* x) {
      for (Index p = 0; p < l.count(); ++p) {
        const double* y = &l.reference_position()[3 * p];
        if (y[0] == x[0] && y[1] == x[1] && y[2] == x[2]) return v[p];
      }
      return std::nan("");
    };
    Index same = 0;
    for (Index p = 0; p < a.count(); ++p)
      same += at(b, vb, &a.reference_position()[3 * p]) == va[p];
    CHECK(same == a.count());
    // A band of the lattice (a process's layers) and a lattice with particles removed.
    Lattice band = Lattice::band(3, 1e-3, box, 3, 6);
    const Arr vband = sample(f, band, 1e-9);
    Index band_same = 0;
    for (Index p = 0; p < band.count(); ++p)
      band_same += at(a, va, &band.reference_position()[3 * p]) == vband[p];
    CHECK(band_same == band.count());
    Lattice c(3, 1e-3, box);
    c.remove_particles([](const double* x) { return x[0] < 0.01; });
    const Arr vc = sample(f, c, 1e-9);
    Index kept_same = 0;
    for (Index p = 0; p < c.count(); ++p)
      kept_same += at(a, va, &c.reference_position()[3 * p]) == vc[p];
    CHECK(kept_same == c.count());
    // Another seed, another field.
    f.seed = 43;
    CHECK((sample(f, a, 1e-9) != va).count() == a.count());
  }

  TEST_CASE("weakest-link scaling: (V / V_ref)^(-1/m)") {
    RandomField f;
    f.mean = 1;
    f.marginal = RandomField::Marginal::Weibull;
    f.weibull_modulus = 10;
    Lattice l(2, 1e-3, {0, 0, 0.01, 0.01});
    const Arr plain = sample(f, l, 1e-9);
    f.reference_volume = 8e-9;
    const Arr scaled = sample(f, l, 1e-9);
    CHECK((scaled / plain - std::pow(1.0 / 8, -0.1)).abs().maxCoeff() < 1e-14);
  }

  TEST_CASE("absurd fields are refused with the field's name") {
    RandomField f;
    f.mean = -1;
    CHECK_THROWS_WITH(validate(f), doctest::Contains("mean = -1"));
    f.mean = 1;
    f.correlation_length = -1;
    CHECK_THROWS_WITH(validate(f), doctest::Contains("correlation_length"));
    f.correlation_length = 0;
    f.marginal = RandomField::Marginal::Weibull;
    CHECK_THROWS_WITH(validate(f), doctest::Contains("weibull_modulus"));
    f.weibull_modulus = 1000;
    CHECK_THROWS_WITH(validate(f), doctest::Contains("[0.5, 100]"));
    f.weibull_modulus = 10;
    f.cov = 0.1;
    CHECK_THROWS_WITH(validate(f), doctest::Contains("not both"));
    f.marginal = RandomField::Marginal::Normal;
    f.weibull_modulus = 0;
    f.reference_volume = 1;
    CHECK_THROWS_WITH(validate(f), doctest::Contains("reference_volume"));
  }

}  // TEST_SUITE
