#include "engine/model/random_field.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <vector>

#include "engine/model/lattice.hpp"

namespace lpm {

namespace {

// A counter-based generator: the noise at a node is a function of (seed, node) alone, so no
// order of generation, thread or process can change it (SplitMix64's finaliser).
std::uint64_t mix(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
// A uniform in (0, 1): 53 bits, never 0.
double uniform(std::uint64_t seed, std::uint64_t counter) {
  const std::uint64_t z = mix(mix(seed) ^ mix(counter + 0x632be59bd9b4e019ULL));
  return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;
}
// A standard normal per node (Box-Muller on two uniforms of the node).
double normal(std::uint64_t seed, std::uint64_t node) {
  const double u1 = uniform(seed, 2 * node), u2 = uniform(seed, 2 * node + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

double correlation(RandomField::Kernel kernel, double r_over_l) {
  return kernel == RandomField::Kernel::Gaussian ? std::exp(-r_over_l * r_over_l)
                                                 : std::exp(-r_over_l);
}
// The distance beyond which rho < 1e-7: the torus need not be larger than the body by more.
double cutoff(RandomField::Kernel kernel) {
  return kernel == RandomField::Kernel::Gaussian ? std::sqrt(std::log(1e7)) : std::log(1e7);
}

// The smallest size >= n with no prime factor above 7 (FFTW's fast sizes).
Index fft_size(Index n) {
  for (Index m = std::max<Index>(n, 1);; ++m) {
    Index r = m;
    for (Index p : {2, 3, 5, 7})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
}

struct FftwFree {
  void operator()(void* p) const { fftw_free(p); }
};
using RealBuffer = std::unique_ptr<double[], FftwFree>;
using ComplexBuffer = std::unique_ptr<fftw_complex[], FftwFree>;

// FFTW's planner is not thread-safe; set-up may run on a second thread (Simulation).
std::mutex& planner_mutex() {
  static std::mutex m;
  return m;
}

// One real-to-complex or complex-to-real transform of the torus's shape (slowest first).
void transform(const std::vector<int>& shape, double* real, fftw_complex* spectrum, bool forward) {
  fftw_plan plan;
  {
    std::lock_guard<std::mutex> lock(planner_mutex());
    const int rank = static_cast<int>(shape.size());
    // FFTW_ESTIMATE chooses the algorithm from the sizes and the buffers' alignment alone
    // (fftw_malloc aligns them), never from timings: the same bits on every run.
    plan = forward ? fftw_plan_dft_r2c(rank, shape.data(), real, spectrum, FFTW_ESTIMATE)
                   : fftw_plan_dft_c2r(rank, shape.data(), spectrum, real, FFTW_ESTIMATE);
  }
  LPM_REQUIRE(plan != nullptr, "random field: FFTW could not plan a transform");
  fftw_execute(plan);
  std::lock_guard<std::mutex> lock(planner_mutex());
  fftw_destroy_plan(plan);
}

}  // namespace

const char* to_string(RandomField::Kernel kernel) {
  return kernel == RandomField::Kernel::Gaussian ? "gaussian" : "exponential";
}
const char* to_string(RandomField::Marginal marginal) {
  switch (marginal) {
    case RandomField::Marginal::Normal:
      return "normal";
    case RandomField::Marginal::Lognormal:
      return "lognormal";
    case RandomField::Marginal::Weibull:
      return "weibull";
  }
  return "";
}

namespace {
double weibull_cov(double m) {
  const double g1 = std::tgamma(1 + 1 / m), g2 = std::tgamma(1 + 2 / m);
  return std::sqrt(std::max(0.0, g2 / (g1 * g1) - 1));
}
constexpr double kMinModulus = 0.5, kMaxModulus = 100.0;
}  // namespace

double weibull_modulus(const RandomField& f) {
  if (f.weibull_modulus > 0) return f.weibull_modulus;
  // The CoV falls monotonically with m: bisection on log m.
  double lo = std::log(kMinModulus), hi = std::log(kMaxModulus);
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (weibull_cov(std::exp(mid)) > f.cov ? lo : hi) = mid;
  }
  return std::exp(0.5 * (lo + hi));
}

void validate(const RandomField& f) {
  LPM_REQUIRE(std::isfinite(f.mean) && f.mean > 0, "random field: mean = ", f.mean,
              " must be > 0 (the parameter's mean value)");
  LPM_REQUIRE(std::isfinite(f.correlation_length) && f.correlation_length >= 0,
              "random field: correlation_length = ", f.correlation_length,
              " m must be >= 0 (0 draws an independent value per particle)");
  if (f.marginal == RandomField::Marginal::Weibull) {
    LPM_REQUIRE(f.weibull_modulus > 0 || f.cov > 0,
                "random field: a weibull marginal needs weibull_modulus (or cov, whose modulus it "
                "takes)");
    LPM_REQUIRE(!(f.weibull_modulus > 0 && f.cov > 0),
                "random field: give weibull_modulus or cov, not both (the modulus fixes the CoV: m "
                "= ",
                f.weibull_modulus, " has CoV ", weibull_cov(f.weibull_modulus), ")");
    if (f.weibull_modulus > 0)
      LPM_REQUIRE(f.weibull_modulus >= kMinModulus && f.weibull_modulus <= kMaxModulus,
                  "random field: weibull_modulus = ", f.weibull_modulus, " must lie in [",
                  kMinModulus, ", ", kMaxModulus, "]");
    else
      LPM_REQUIRE(f.cov <= weibull_cov(kMinModulus) && f.cov >= weibull_cov(kMaxModulus),
                  "random field: cov = ", f.cov, " has no weibull_modulus in [", kMinModulus, ", ",
                  kMaxModulus, "] (CoV ", weibull_cov(kMaxModulus), " to ",
                  weibull_cov(kMinModulus), ")");
    LPM_REQUIRE(std::isfinite(f.reference_volume) && f.reference_volume >= 0,
                "random field: reference_volume = ", f.reference_volume, " must be > 0");
  } else {
    LPM_REQUIRE(std::isfinite(f.cov) && f.cov >= 0 && f.cov < 10, "random field: cov = ", f.cov,
                " must lie in [0, 10)");
    LPM_REQUIRE(f.weibull_modulus == 0, "random field: weibull_modulus needs marginal = 'weibull'");
    LPM_REQUIRE(f.reference_volume == 0,
                "random field: reference_volume (weakest-link scaling) needs marginal = 'weibull'");
  }
}

std::string describe(const RandomField& f) {
  std::string s = std::string(to_string(f.marginal)) + "(mean=" + detail::concat(f.mean);
  if (f.marginal == RandomField::Marginal::Weibull)
    s += ", weibull_modulus=" + detail::concat(weibull_modulus(f));
  else
    s += ", cov=" + detail::concat(f.cov);
  if (f.reference_volume > 0) s += ", reference_volume=" + detail::concat(f.reference_volume);
  if (f.correlation_length > 0)
    s += std::string(", ") + to_string(f.kernel) +
         " correlation_length=" + detail::concat(f.correlation_length);
  else
    s += ", independent per particle";
  return s + ", seed=" + std::to_string(f.seed) + ")";
}

double marginal_value(const RandomField& f, double g) {
  switch (f.marginal) {
    case RandomField::Marginal::Normal:
      return f.mean * (1 + f.cov * g);
    case RandomField::Marginal::Lognormal: {
      const double s2 = std::log1p(f.cov * f.cov);
      return f.mean * std::exp(std::sqrt(s2) * g - 0.5 * s2);
    }
    case RandomField::Marginal::Weibull: {
      const double m = weibull_modulus(f);
      const double scale = f.mean / std::tgamma(1 + 1 / m);
      // 1 - Phi(g) = erfc(g / sqrt 2) / 2, accurate in both tails.
      const double survival = 0.5 * std::erfc(g / std::sqrt(2.0));
      return scale * std::pow(-std::log(survival), 1 / m);
    }
  }
  return 0.0;
}

Arr standard_gaussian_cells(const RandomField& f, int dim, double spacing,
                            const std::array<Index, 3>& cells) {
  Index count = 1;
  for (int a = 0; a < dim; ++a) count *= cells[a];
  Arr g(count);
  if (!(f.correlation_length > 0)) {
    for (Index c = 0; c < count; ++c) g[c] = normal(f.seed, static_cast<std::uint64_t>(c));
    return g;
  }
  const double l_cells = f.correlation_length / spacing;
  // The torus: each axis n + the kernel's reach, at most 2n (then the embedding is the
  // classical one, exact for every pair of cells). Any rho beyond the reach is below 1e-7.
  // Where the embedding's spectrum has negative values (smooth kernels, long l), the torus
  // grows until they hold less than 1e-6 of the variance, and they are set to 0.
  double reach = cutoff(f.kernel) * l_cells;
  for (int attempt = 0;; ++attempt) {
    std::array<Index, 3> P{1, 1, 1};
    Index total = 1;
    for (int a = 0; a < dim; ++a) {
      const Index pad = std::min<Index>(cells[a], static_cast<Index>(std::ceil(reach)) + 1);
      P[a] = fft_size(cells[a] + std::max<Index>(pad, 1));
      total *= P[a];
    }
    LPM_REQUIRE(total <= (Index(1) << 31), "random field: the embedding's grid of ", total,
                " cells is too large (correlation_length = ", f.correlation_length,
                " m against Dp = ", spacing, " m)");
    std::vector<int> shape;  // FFTW's order: slowest axis first
    for (int a = dim - 1; a >= 0; --a) shape.push_back(static_cast<int>(P[a]));
    const Index half = total / P[0] * (P[0] / 2 + 1);
    RealBuffer real(static_cast<double*>(fftw_malloc(sizeof(double) * total)));
    ComplexBuffer spec(static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * half)));
    LPM_REQUIRE(real && spec, "random field: out of memory for ", total, " cells");
    // The embedded correlation: rho of each node's nearest image of the origin.
    for (Index k = 0; k < P[2]; ++k)
      for (Index j = 0; j < P[1]; ++j)
        for (Index i = 0; i < P[0]; ++i) {
          const double dx = static_cast<double>(std::min(i, P[0] - i));
          const double dy = static_cast<double>(std::min(j, P[1] - j));
          const double dz = static_cast<double>(std::min(k, P[2] - k));
          real[i + P[0] * (j + P[1] * k)] =
              correlation(f.kernel, std::sqrt(dx * dx + dy * dy + dz * dz) / l_cells);
        }
    transform(shape, real.get(), spec.get(), true);
    std::vector<double> root(half);
    double negative = 0.0, positive = 0.0;
    for (Index q = 0; q < half; ++q) {
      const double lambda = spec[q][0];  // real: the embedding is even
      // A half-spectrum entry stands for itself and, off the x = 0 and x = P/2 planes, its
      // mirror too; the sums below only compare magnitudes, so count each once.
      if (lambda < 0)
        negative -= lambda;
      else
        positive += lambda;
      root[q] = std::sqrt(std::max(lambda, 0.0));
    }
    if (negative > 1e-6 * positive && attempt < 3) {
      reach *= 2;
      continue;
    }
    // White noise on the torus, its spectrum shaped by sqrt(lambda), and back. The variance
    // is sum(lambda+)/N, 1 up to the clipped part: scaled to 1 exactly.
    for (Index q = 0; q < total; ++q) real[q] = normal(f.seed, static_cast<std::uint64_t>(q));
    transform(shape, real.get(), spec.get(), true);
    double sum_positive = 0.0;  // over the whole spectrum: the half's mirrors counted
    for (Index q = 0; q < half; ++q) {
      const Index ix = q % (P[0] / 2 + 1);
      const bool mirrored = ix != 0 && !(P[0] % 2 == 0 && ix == P[0] / 2);
      sum_positive += (mirrored ? 2.0 : 1.0) * root[q] * root[q];
      spec[q][0] *= root[q];
      spec[q][1] *= root[q];
    }
    transform(shape, real.get(), spec.get(), false);
    const double variance = sum_positive / static_cast<double>(total);
    const double scale = 1.0 / (static_cast<double>(total) * std::sqrt(variance));
    for (Index k = 0; k < cells[2]; ++k)
      for (Index j = 0; j < cells[1]; ++j)
        for (Index i = 0; i < cells[0]; ++i)
          g[i + cells[0] * (j + cells[1] * k)] = scale * real[i + P[0] * (j + P[1] * k)];
    return g;
  }
}

Arr cell_values(const RandomField& f, const Lattice& lattice, double particle_volume) {
  const int dim = lattice.dim();
  const double Dp = lattice.spacing();
  Arr g = standard_gaussian_cells(f, dim, Dp, Lattice::cells(dim, Dp, lattice.box()));
  double factor = 1.0;
  if (f.reference_volume > 0)
    factor = std::pow(particle_volume / f.reference_volume, -1.0 / weibull_modulus(f));
  for (Index c = 0; c < g.size(); ++c) g[c] = factor * marginal_value(f, g[c]);
  return g;
}

Arr at_particles(const Arr& values, const Lattice& lattice) {
  const int dim = lattice.dim();
  const double Dp = lattice.spacing();
  const std::array<Index, 3> n = Lattice::cells(dim, Dp, lattice.box());
  const auto& X = lattice.reference_position();
  const auto& box = lattice.box();
  Arr out(lattice.count());
  for (Index p = 0; p < lattice.count(); ++p) {
    Index cell = 0, stride = 1;
    for (int a = 0; a < dim; ++a) {
      const Index c = std::llround((X[p * dim + a] - box[a]) / Dp - 0.5);
      LPM_ASSERT(c >= 0 && c < n[a]);
      cell += stride * std::clamp<Index>(c, 0, n[a] - 1);
      stride *= n[a];
    }
    out[p] = values[cell];
  }
  return out;
}

Arr sample(const RandomField& f, const Lattice& lattice, double particle_volume) {
  return at_particles(cell_values(f, lattice, particle_volume), lattice);
}

}  // namespace lpm
