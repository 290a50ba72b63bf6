// The time step as a whole (Eqs. 13-17 with Eqs. 18 and 5): wave speed, energy, stability,
// momentum, phases, options, allocation-free steps and thread invariance.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "../support.hpp"
#include "engine/core/parallel.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/matrix/stiffness.hpp"
#include "engine/model/stress.hpp"

// ---- allocation counting -----------------------------------------------------------------
// EIGEN_RUNTIME_NO_MALLOC only asserts, and asserts are off in Release. Instead every heap
// allocation of the process is counted by interposing malloc and friends (glibc: symbols of
// the executable take precedence over libc's, for the static engine library, libstdc++'s
// operator new, libgomp and Eigen alike) and forwarding to glibc's own entry points.
// Sanitizers interpose malloc themselves, so the counter is left out of such builds.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LPM_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define LPM_COUNT_ALLOCATIONS 0
#endif
#endif
#if !defined(LPM_COUNT_ALLOCATIONS) && defined(__GLIBC__)
#define LPM_COUNT_ALLOCATIONS 1
#endif
#if !defined(LPM_COUNT_ALLOCATIONS)
#define LPM_COUNT_ALLOCATIONS 0
#endif

#if LPM_COUNT_ALLOCATIONS
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);
}
namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
inline void count_allocation() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace
extern "C" {
void* malloc(std::size_t n) noexcept {
  count_allocation();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  count_allocation();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) noexcept {
  count_allocation();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) noexcept {
  count_allocation();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) noexcept {
  count_allocation();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) noexcept {
  count_allocation();
  void* p = __libc_memalign(alignment, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void free(void* p) noexcept { __libc_free(p); }
}

namespace {

// Counts the heap allocations made while f runs (on every thread).
template <class F>
long allocations_during(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}

}  // namespace
#endif  // LPM_COUNT_ALLOCATIONS
// -----------------------------------------------------------------------------------------

using namespace lpm;
using lpm::test::block_body;
using lpm::test::dense_stiffness;
using lpm::test::elastic_options;
using lpm::test::damaging_plate;
using lpm::test::with_nu;

namespace {

bool has(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

// v^T K(D) v at the current damage.
double vKv(Simulation& sim, const Vec& v) {
  Vec F;
  sim.internal_force(v, F);
  return -v.dot(F);
}

// docs/theory.md §6: for x'' = -w^2 x Eqs. 13-17 are the map [[1 - h^2/2, dt (1 - h^2/4)],
// [-w^2 dt, 1 - h^2/2]] (h = w dt), of determinant 1, which conserves w^2 x^2 + (1 - h^2/4) v^2
// exactly. Summed over the modes of M^-1 K (M = m I):
//   Q = 1/2 u^T K u + 1/2 m |v|^2 - dt^2/8 v^T K v
// is invariant for a free linear lattice, to round-off.
double discrete_invariant(Simulation& sim) {
  const Energies e = sim.energy();
  return e.strain + e.kinetic - sim.dt() * sim.dt() / 8.0 * vKv(sim, sim.velocity());
}

// The fundamental longitudinal mode of a free-free strip in elementary rod theory:
// u_x = A cos(pi x / L), with the lateral contraction of uniaxial stress,
// u_y = -ratio eps_xx (y - y_c), ratio = nu (plane stress) or nu / (1 - nu) (plane strain).
// Without the contraction the free lateral faces are out of balance and the initial field
// also excites lateral modes of much higher frequency.
Vec rod_mode(const Lattice& l, double amplitude, double ratio) {
  const double x0 = l.box()[0], L = l.box()[2] - x0, yc = 0.5 * (l.box()[1] + l.box()[3]);
  Vec u = Vec::Zero(2 * l.count());
  for (Index i = 0; i < l.count(); ++i) {
    const double x = l.reference_position()[2 * i] - x0, y = l.reference_position()[2 * i + 1];
    const double exx = -amplitude * (M_PI / L) * std::sin(M_PI * x / L);
    u[2 * i] = amplitude * std::cos(M_PI * x / L);
    u[2 * i + 1] = -ratio * exx * (y - yc);
  }
  return u;
}

}  // namespace

TEST_SUITE("simulation") {

TEST_CASE("phases: the step holds only what the scene needs") {
  const double a = 1e-3;
  auto plain = [&](bool fracture) { return block_body(Model::PlaneStress, lpm::test::concrete(fracture), a, 6, 5); };
  auto order_ok = [](const std::vector<std::string>& names) {
    // simulation.hpp: predict -> forces -> [tractions] -> correct -> [velocity_bcs] ->
    // [damage] -> [crack_tracking] -> [stability_check] (other phases may sit in between).
    const std::vector<std::string> canonical = {"predict", "forces", "tractions", "correct", "velocity_bcs",
                                                "damage", "crack_tracking", "stability_check"};
    int last = -1;
    for (const auto& n : names) {
      const auto it = std::find(canonical.begin(), canonical.end(), n);
      if (it == canonical.end()) continue;
      const int pos = static_cast<int>(it - canonical.begin());
      if (pos <= last) return false;
      last = pos;
    }
    return true;
  };
  {
    Simulation sim(plain(false));  // elastic material, default options
    const auto names = sim.phase_names();
    CHECK_FALSE(sim.damage_enabled());
    CHECK_FALSE(has(names, "damage"));
    CHECK_FALSE(has(names, "tractions"));
    CHECK_FALSE(has(names, "velocity_bcs"));
    CHECK_FALSE(has(names, "crack_tracking"));
    CHECK(has(names, "predict"));
    CHECK(has(names, "forces"));
    CHECK(has(names, "correct"));
    CHECK(order_ok(names));
  }
  {
    Simulation sim(plain(true));  // strength and G_f: damage on by default
    CHECK(sim.damage_enabled());
    CHECK(has(sim.phase_names(), "damage"));
    CHECK(order_ok(sim.phase_names()));
  }
  {
    Simulation sim(plain(true), elastic_options());
    CHECK_FALSE(sim.damage_enabled());
    CHECK_FALSE(has(sim.phase_names(), "damage"));
  }
  {
    Body body = plain(true);
    const SetId left = body.lattice().add_set([&](const double* x) { return x[0] < a; });
    const SetId right = body.lattice().add_set([&](const double* x) { return x[0] > 5 * a; });
    body.traction_bc(right, 0, 1e6);
    body.velocity_bc(left, 0, ramp(1.0, 1e-6));
    Simulation sim(std::move(body));
    CHECK(has(sim.phase_names(), "tractions"));
    CHECK(has(sim.phase_names(), "velocity_bcs"));
    CHECK_FALSE(has(sim.phase_names(), "crack_tracking"));
    sim.add_crack_tracker("c", {0, 0, 0}, left);
    CHECK(has(sim.phase_names(), "crack_tracking"));
    CHECK(order_ok(sim.phase_names()));
    // A set added to the running simulation holds the particles of its predicate and
    // leaves the body's boundary conditions alone.
    const auto before = sim.phase_names();
    const SetId late = sim.add_set([&](const double* x) { return x[0] < a; });
    CHECK(sim.body().lattice().set(late) == sim.body().lattice().set(left));
    CHECK(sim.phase_names() == before);
  }
  // damage = true without strength and G_f is an error.
  SimulationOptions on;
  on.damage = true;
  CHECK_THROWS_AS(Simulation(plain(false), on), lpm::Error);
}

TEST_CASE("bad options are refused with a message naming the value") {
  const auto body = [] { return block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 4, 4); };
  SimulationOptions o = elastic_options();
  o.dt = -2.5e-9;
  CHECK_THROWS_WITH_AS(Simulation(body(), o), doctest::Contains(detail::concat(-2.5e-9).c_str()), lpm::Error);
  o.dt = 0.0;
  CHECK_THROWS_AS(Simulation(body(), o), lpm::Error);
  o = elastic_options();
  o.dt_safety = -0.75;
  CHECK_THROWS_WITH_AS(Simulation(body(), o), doctest::Contains("-0.75"), lpm::Error);
  o.dt_safety = 0.0;
  CHECK_THROWS_AS(Simulation(body(), o), lpm::Error);
  o = elastic_options();
  o.stability_check_every = 0;
  CHECK_THROWS_AS(Simulation(body(), o), lpm::Error);
  // Fields of the wrong size.
  Simulation sim(body(), elastic_options());
  CHECK_THROWS_WITH_AS(sim.set_displacement(Vec::Zero(7)), doctest::Contains("7"), lpm::Error);
  CHECK_THROWS_WITH_AS(sim.set_velocity(Vec::Zero(9)), doctest::Contains("9"), lpm::Error);
  CHECK_THROWS_AS(sim.set_damage(Arr::Constant(sim.particles(), 1.5)), lpm::Error);
}

TEST_CASE("lstar_factor scales the characteristic length of the damage law (Eq. 10)") {
  // Eq. 10: H_S = H l* / (1 - H l*), H = sigma_U^2 / (2 Gf E); the simulation must build its
  // law with l* = lstar_factor * Dp, and refuse a factor that puts l* past 2 Gf E / sigma_U^2.
  const lpm::Material steel = lpm::test::steel(/*fracture=*/true);
  const double dp = 0.5e-3;
  for (double factor : {1.0, 2.0, 3.0}) {
    SimulationOptions o;
    o.damage = true;
    o.regularization = lpm::Regularization::Paper;
    o.lstar_factor = factor;
    Simulation sim(block_body(Model::PlaneStress, steel, dp, 4, 4), o);
    REQUIRE(sim.damage_law() != nullptr);
    const double H = *steel.strength * *steel.strength / (2 * *steel.fracture_energy * steel.E);
    CHECK(sim.damage_law()->H_S() == doctest::Approx(H * factor * dp / (1 - H * factor * dp)).epsilon(1e-14));
  }
  SimulationOptions bad;
  bad.damage = true;
  bad.regularization = lpm::Regularization::Paper;
  bad.lstar_factor = 0.0;
  CHECK_THROWS_WITH_AS(Simulation(block_body(Model::PlaneStress, steel, dp, 4, 4), bad),
                       doctest::Contains("lstar_factor"), lpm::Error);
  bad.lstar_factor = 2 * *steel.fracture_energy * steel.E / (*steel.strength * *steel.strength) / dp;
  CHECK_THROWS_AS(Simulation(block_body(Model::PlaneStress, steel, dp, 4, 4), bad), lpm::Error);
}

TEST_CASE("the default time step is Eq. 15 with the model's longitudinal speed; run_until") {
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    Body body = model == Model::ThreeD ? block_body(model, lpm::test::steel(), 1e-3, 3, 3, 3)
                                       : block_body(model, lpm::test::steel(), 1e-3, 4, 4);
    Simulation sim(std::move(body));
    CHECK(sim.dt() == doctest::Approx(0.8 * 1e-3 / wave_speeds(lpm::test::steel(), model).longitudinal).epsilon(1e-14));
  }
  Simulation sim(block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 4, 4));
  const double dt = sim.dt();
  sim.run_until(10 * dt);  // lands on a step: no extra step for round-off
  CHECK(sim.step_count() == 10);
  sim.run_until(20.5 * dt);
  CHECK(sim.step_count() == 21);
  CHECK(sim.time() == doctest::Approx(21 * dt).epsilon(1e-14));
  sim.run_until(5 * dt);  // in the past: nothing to do
  CHECK(sim.step_count() == 21);
}

TEST_CASE("the default step is stable for every admissible nu; a user step above the limit is refused") {
  // Eq. 15's 0.8 Dp/c alone is above 2/omega_max for nu < 0 (docs/theory.md §6: 1.02x at
  // nu = -0.1, 1.27x at -0.7 in plane stress). The default is min(0.8 Dp/c, 0.95 dt_limit):
  // checked against the dense eigensolver's exact limit; for the benchmark materials'
  // nu = 0.18-0.3, Eq. 15 still binds and the step is unchanged.
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    for (double nu : {-0.9, -0.7, -0.2, -0.1, 0.0, 0.18, 0.2, 0.3}) {
      CAPTURE(to_string(model));
      CAPTURE(nu);
      const Material m = lpm::test::with_nu(lpm::test::steel(), nu);
      Body body = model == Model::ThreeD ? block_body(model, m, 1e-3, 4, 4, 4) : block_body(model, m, 1e-3, 8, 8);
      Simulation sim(std::move(body), elastic_options());
      const SpMat K = stiffness_matrix(sim.operators());
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(K) / sim.operators().mass,
                                                        Eigen::EigenvaluesOnly);
      const double exact = 2.0 / std::sqrt(es.eigenvalues().maxCoeff());
      const double paper = 0.8 * 1e-3 / wave_speeds(m, model).longitudinal;
      CHECK(sim.dt() <= exact);
      CHECK(sim.dt() == doctest::Approx(std::min(paper, kDtLimitFraction * sim.dt_limit())).epsilon(1e-14));
      if (nu >= 0.18) CHECK(sim.dt() == paper);
      if (nu <= -0.7) CHECK(sim.dt() < paper);
    }
  }
  const auto body = [] { return block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 6, 6); };
  Simulation probe(body(), elastic_options());
  const double limit = probe.dt_limit();
  SimulationOptions o = elastic_options();
  o.dt = 1.01 * limit;
  CHECK_THROWS_WITH_AS(Simulation(body(), o), doctest::Contains("exceeds the stable limit"), lpm::Error);
  o.dt = 0.99 * limit;  // a stable user step above the default's fraction is the user's call
  CHECK(Simulation(body(), o).dt() == 0.99 * limit);
  o = elastic_options();
  o.dt_safety = 1.2;  // 1.2 Dp/c > the limit for this steel (0.98 Dp/c)
  CHECK_THROWS_WITH_AS(Simulation(body(), o), doctest::Contains("dt_safety = 1.2"), lpm::Error);
  o.allow_unstable_dt = true;
  CHECK(Simulation(body(), o).dt() > limit);
}

TEST_CASE("no-damage zones: their particles keep D = 0, the rest of the body damages as before") {
  // A hard pull damages the loaded rows themselves (the issue users meet at moderate
  // rates). Marking the top three rows elastic keeps their D at exactly 0; away from the
  // zone damage still grows.
  const int n = 20;
  const double a = 1e-3;
  double zone_max[2] = {0, 0}, elsewhere_max[2] = {0, 0};
  for (int with_zone = 0; with_zone < 2; ++with_zone) {
    Body body = damaging_plate(n, 20.0);
    const SetId rows = body.lattice().add_set([&](const double* x) { return x[1] > (n - 3) * a; });
    if (with_zone) body.no_damage(rows);
    Simulation sim(std::move(body));
    sim.run_until(20e-6);
    const Arr& D = sim.damage();
    const auto& in_zone = sim.body().lattice().set(rows);
    std::vector<char> mark(D.size(), 0);
    for (Index p : in_zone) {
      mark[p] = 1;
      zone_max[with_zone] = std::max(zone_max[with_zone], D[p]);
    }
    for (Index p = 0; p < D.size(); ++p)
      if (!mark[p]) elsewhere_max[with_zone] = std::max(elsewhere_max[with_zone], D[p]);
  }
  MESSAGE("max D in the top rows: " << zone_max[0] << " without the zone, " << zone_max[1] << " with it");
  CHECK(zone_max[0] > 0.5);   // the loaded rows do damage without the zone
  CHECK(zone_max[1] == 0.0);  // exactly: D is never set there
  CHECK(elsewhere_max[1] > 0.5);
  CHECK_THROWS_AS(damaging_plate(4, 1.0).no_damage(SetId{99}), lpm::Error);
}

TEST_CASE("stable_dt is 2 / omega_max of M^-1 K, from a dense eigensolver") {
  // docs/theory.md §6: the exact limit is 2 / omega_max. Lanczos converges to the largest
  // eigenvalue from below; after 80 iterations on these few-hundred-dof problems it agrees
  // with the dense value to ~1e-6 (tolerance), far inside the few % that matter.
  auto rng = lpm::test::seeded_rng(1234);
  for (Model model : {Model::PlaneStress, Model::PlaneStrain, Model::ThreeD}) {
    CAPTURE(to_string(model));
    Body body = model == Model::ThreeD ? block_body(model, lpm::test::concrete(), 1e-3, 4, 4, 4)
                                       : block_body(model, lpm::test::concrete(), 1e-3, 10, 9);
    const double m = body.material().rho * body.particle_volume();
    Simulation sim(std::move(body), elastic_options());
    for (bool damaged : {false, true}) {
      if (damaged) sim.set_damage(lpm::test::random_arr(sim.particles(), rng, 0.0, 0.9));
      const Eigen::MatrixXd K = dense_stiffness(sim);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (K + K.transpose()), Eigen::EigenvaluesOnly);
      const double omega_max = std::sqrt(eig.eigenvalues().maxCoeff() / m);
      CHECK(sim.stable_dt() == doctest::Approx(2.0 / omega_max).epsilon(1e-6));
    }
  }
}

TEST_CASE("stable_dt on free square lattices matches docs/theory.md §6") {
  // docs/theory.md §6: steel (190 GPa, 0.3, 8000) at a = 1 mm: 1.93e-7 s,
  // concrete (32 GPa, 0.2, 2450): 2.50e-7 s, i.e. 0.90-0.96 a / sqrt(E / rho). Quoted to 3
  // digits; the tolerance of 2% covers that rounding and the lattice size (a 40 x 40 block).
  const double a = 1e-3;
  struct Row {
    Material m;
    double expected;
  };
  for (const Row& r : {Row{lpm::test::steel(), 1.93e-7}, Row{lpm::test::concrete(), 2.50e-7}}) {
    CAPTURE(r.m.E);
    Simulation sim(block_body(Model::PlaneStress, r.m, a, 40, 40), elastic_options());
    const double dt = sim.stable_dt();
    MESSAGE("stable_dt = " << dt << " s, " << dt / (a / std::sqrt(r.m.E / r.m.rho)) << " a/sqrt(E/rho)");
    CHECK(dt == doctest::Approx(r.expected).epsilon(0.02));
    const double ratio = dt / (a / std::sqrt(r.m.E / r.m.rho));
    CHECK(ratio > 0.90 * 0.99);
    CHECK(ratio < 0.96 * 1.01);
    // The paper's Eq. 15 (dt = 0.8 Dp / c_l) is then 80-88% of the limit.
    CHECK(sim.dt() / dt > 0.80 * 0.99);
    CHECK(sim.dt() / dt < 0.88 * 1.01);
  }
}

TEST_CASE("stable_dt converges at second order in 1/n as a free lattice grows") {
  // The top mode of a free n-cell chain has omega = omega_inf cos(pi / 2n), so the limit
  // approaches its infinite-lattice value as 1 + pi^2 / (8 n^2): successive differences for
  // n = 20, 40, 80 shrink by 4. 300 Lanczos iterations so that the n = 80 value (12800 dofs)
  // is converged well below the differences compared (~1e-10 s).
  std::vector<double> dts;
  for (int n : {20, 40, 80}) {
    Simulation sim(block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, n, n), elastic_options());
    dts.push_back(sim.stable_dt(300));
  }
  const double ratio = (dts[0] - dts[1]) / (dts[1] - dts[2]);
  const double extrapolated = dts[2] - (dts[1] - dts[2]) / 3.0;  // Richardson, order 2
  MESSAGE("stable_dt n=20,40,80: " << dts[0] << ", " << dts[1] << ", " << dts[2] << "; ratio " << ratio
                                    << "; extrapolated " << extrapolated << " s (theory.md §6: 1.93e-7)");
  CHECK(dts[0] > dts[1]);
  CHECK(dts[1] > dts[2]);
  CHECK(ratio == doctest::Approx(4.0).epsilon(0.15));  // the order, not its constant
  CHECK(extrapolated == doctest::Approx(1.93e-7).epsilon(0.02));
}

TEST_CASE("free vibration: the discrete invariant is exact and K + W stays within 0.1%") {
  // Eqs. 13-17 conserve Q = W + K - dt^2/8 v^T K v (see discrete_invariant), so with v(0) = 0
  // K + W - E(0) = dt^2/8 (v^T K v)(t): it oscillates and never drifts. For one mode of
  // frequency w this is (w dt)^2 / 4 K(t), so max |dE| / E = (w dt)^2 / 4. The initial field
  // is the rod-theory fundamental of an 80-cell strip, w = pi c_rod / L with c_rod = sqrt(E' /
  // rho), E' = E (plane stress) or E / (1 - nu^2) (plane strain), at the default dt (Eq. 15):
  // (w dt)^2 / 4 ~ 2.3e-4, inside the 0.1% of the test's name. The measured maximum is compared with it
  // within 20%: rod theory is approximate for a strip 1/4 as wide as long, and the initial shape
  // is not exactly a lattice mode. Tolerance on Q: round-off over 2000 steps.
  for (Model model : {Model::PlaneStress, Model::PlaneStrain}) {
    CAPTURE(to_string(model));
    const Material mat = with_nu(lpm::test::steel(), 0.25);
    const int nx = 80;
    Body body = block_body(model, mat, 1e-3, nx, 20);
    const double plane_strain = model == Model::PlaneStrain;
    const Vec u0 = rod_mode(body.lattice(), 1e-6, plane_strain ? mat.nu / (1 - mat.nu) : mat.nu);
    Simulation sim(std::move(body), elastic_options());
    sim.set_displacement(u0);
    const Energies e0 = sim.energy();
    const double E0 = e0.kinetic + e0.strain, Q0 = discrete_invariant(sim);
    double worst_energy = 0.0, worst_invariant = 0.0, kinetic_max = 0.0;
    for (int s = 0; s < 200; ++s) {
      sim.step(10);
      const Energies e = sim.energy();
      worst_energy = std::max(worst_energy, std::abs(e.kinetic + e.strain - E0) / E0);
      if (s % 10 == 9) worst_invariant = std::max(worst_invariant, std::abs(discrete_invariant(sim) - Q0) / Q0);
      kinetic_max = std::max(kinetic_max, e.kinetic / E0);
    }
    const double E_rod = plane_strain ? mat.E / (1 - mat.nu * mat.nu) : mat.E;
    const double omega_dt = M_PI * std::sqrt(E_rod / mat.rho) / (nx * 1e-3) * sim.dt();
    MESSAGE("max |dE|/E = " << worst_energy << " (rod theory (w dt)^2/4 = " << omega_dt * omega_dt / 4
                            << "), max |dQ|/Q = " << worst_invariant);
    CHECK(worst_energy < 1e-3);
    CHECK(worst_energy == doctest::Approx(omega_dt * omega_dt / 4).epsilon(0.2));
    CHECK(worst_invariant < 1e-9);
    CHECK(kinetic_max > 0.5);  // it really vibrates: energy moves between W and K
    CHECK(sim.energy().external_work == 0.0);
  }
}

TEST_CASE("with boundary conditions, external work = kinetic + strain energy within 0.5%") {
  // A velocity ramp (Eq. 19) on the left edge and a ramped traction on the right edge of a
  // plate at rest. The ramps are long (40 steps) so the excited modes have omega dt << 2 and
  // the discrete energy differs from the continuum one by O((omega dt)^2) only.
  const double a = 1e-3;
  for (int which = 0; which < 3; ++which) {
    CAPTURE(which);  // 0: velocity, 1: traction, 2: both
    Body body = block_body(Model::PlaneStress, lpm::test::steel(), a, 60, 30);
    const SetId left = body.lattice().add_set([&](const double* x) { return x[0] < a; });
    const SetId right = body.lattice().add_set([&](const double* x) { return x[0] > 59 * a; });
    Simulation probe(Body(body), elastic_options());
    const double t0 = 40 * probe.dt();
    if (which != 1) body.velocity_bc(left, 0, ramp(-1.0, t0));
    if (which != 0) body.traction_bc(right, 0, ramp(20e6, t0));
    Simulation sim(std::move(body), elastic_options());
    double worst = 0.0;
    for (int s = 0; s < 6; ++s) {
      sim.step(50);
      const Energies e = sim.energy();
      worst = std::max(worst, std::abs(e.dissipated_balance()) / e.external_work);
    }
    MESSAGE("max |W_ext - K - W| / W_ext = " << worst);
    CHECK(sim.energy().external_work > 0.0);
    CHECK(worst < 5e-3);
  }
}

TEST_CASE("a plane longitudinal wave reaches a probe at distance / c_l") {
  // The left column moves at a constant v0 in x from t = 0 (a velocity step). Until the
  // release waves from the corners arrive (at sqrt(d^2 + (H/2)^2) / c > 1.2 d / c here), the
  // centre line sees a plane uniaxial-strain wave travelling at the model's longitudinal
  // speed (plane stress c_l, plane strain c_d: wave_speeds().longitudinal), behind which
  // v_x = v0. Lattice dispersion spreads the front symmetrically about x = c t (its width grows
  // like t^(1/3), ~1 Dp here), so the arrival is defined as the time v_x first reaches v0 / 2,
  // interpolated linearly between steps; earlier thresholds would catch the dispersive
  // precursor. Tolerance 2%: the half-level offset of a discrete front is < 1 Dp in 60 Dp.
  const double a = 1e-3, v0 = 0.1;
  const int nx = 100, ny = 81, probe_cells = 60;
  for (Model model : {Model::PlaneStress, Model::PlaneStrain}) {
    CAPTURE(to_string(model));
    Body body = block_body(model, lpm::test::steel(), a, nx, ny);
    const SetId left = body.lattice().add_set([&](const double* x) { return x[0] < a; });
    body.velocity_bc(left, 0, v0);
    const Lattice lattice = body.lattice();
    Index probe = -1;
    for (Index i = 0; i < lattice.count(); ++i)
      if (lpm::test::cell_of(lattice, i, 0) == probe_cells && lpm::test::cell_of(lattice, i, 1) == ny / 2) probe = i;
    REQUIRE(probe >= 0);
    const double distance = probe_cells * a;  // from the driven column's centre to the probe's
    const double c = wave_speeds(body.material(), model).longitudinal;
    Simulation sim(std::move(body), elastic_options());
    double previous = 0.0, arrival = -1.0;
    while (sim.time() < 1.15 * distance / c) {
      sim.step();
      const double vx = sim.velocity()[2 * probe];
      if (vx >= 0.5 * v0) {
        const double frac = (0.5 * v0 - previous) / (vx - previous);
        arrival = sim.time() - sim.dt() * (1.0 - frac);
        break;
      }
      previous = vx;
    }
    REQUIRE(arrival > 0.0);
    MESSAGE("arrival " << arrival << " s, d / c = " << distance / c << " s");
    CHECK(arrival == doctest::Approx(distance / c).epsilon(0.02));
  }
}

TEST_CASE("stability: dt above the limit is reported, naming step, time, dt and the limit") {
  auto rng = lpm::test::seeded_rng(777);
  Body body = block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 20, 20);
  Simulation probe(Body(body), elastic_options());
  const double limit = probe.stable_dt();
  SimulationOptions o = elastic_options();
  o.dt = 1.1 * limit;
  o.allow_unstable_dt = true;
  Simulation sim(std::move(body), o);
  sim.set_velocity(lpm::test::random_vec(sim.operators().dofs, rng, -1e-3, 1e-3));
  // At omega dt = 2.2 the map's eigenvalue is -2.43: |v| passes c_l within ~20 steps.
  std::string message;
  try {
    sim.step(2000);
  } catch (const lpm::Error& e) {
    message = e.what();
  }
  MESSAGE(message);
  REQUIRE_FALSE(message.empty());
  CHECK(sim.step_count() < 2000);
  CHECK(message.find("step " + std::to_string(sim.step_count() + 1)) != std::string::npos);
  CHECK(message.find(detail::concat(sim.time() + sim.dt())) != std::string::npos);
  CHECK(message.find(detail::concat(sim.dt())) != std::string::npos);
  CHECK(message.find(detail::concat(limit)) != std::string::npos);
}

TEST_CASE("stability: dt = 0.95 x the limit runs thousands of steps without growth") {
  // The invariant Q is positive definite for omega_max dt < 2 and exactly conserved, so no
  // mode can grow; K + W is bounded by Q / (1 - (omega_max dt)^2 / 4) = Q / (1 - 0.95^2).
  auto rng = lpm::test::seeded_rng(888);
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), 1e-3, 16, 16);
  Simulation probe(Body(body), elastic_options());
  SimulationOptions o = elastic_options();
  o.dt = 0.95 * probe.stable_dt();
  Simulation sim(std::move(body), o);
  sim.set_velocity(lpm::test::random_vec(sim.operators().dofs, rng, -1.0, 1.0));  // all modes
  const double Q0 = discrete_invariant(sim);
  const Energies e0 = sim.energy();
  double worst = 0.0, highest = 0.0;
  for (int s = 0; s < 30; ++s) {
    CHECK_NOTHROW(sim.step(100));
    worst = std::max(worst, std::abs(discrete_invariant(sim) - Q0) / Q0);
    const Energies e = sim.energy();
    highest = std::max(highest, e.kinetic + e.strain);
  }
  MESSAGE("max |dQ|/Q over 3000 steps = " << worst);
  CHECK(worst < 1e-9);
  CHECK(highest <= (e0.kinetic + e0.strain) / (1 - 0.95 * 0.95));
}

TEST_CASE("momentum is conserved with random velocities and evolving damage") {
  // No boundary conditions: every step adds dt sum F = 0 up to round-off
  // (~eps_mach N max|F| dt per step); compared with m sum |v|, the momentum scale.
  auto rng = lpm::test::seeded_rng(31337);
  for (Model model : {Model::PlaneStress, Model::ThreeD}) {
    CAPTURE(to_string(model));
    Body body = model == Model::ThreeD ? block_body(model, lpm::test::concrete(true), 1e-3, 8, 8, 8)
                                       : block_body(model, lpm::test::concrete(true), 1e-3, 30, 30);
    Simulation sim(std::move(body));
    REQUIRE(sim.damage_enabled());
    const Vec v = lpm::test::random_vec(sim.operators().dofs, rng, -4.0, 6.0);  // mean 1 m/s
    sim.set_velocity(v);
    sim.set_damage(lpm::test::random_arr(sim.particles(), rng, 0.0, 0.5));
    const auto P0 = sim.momentum();
    const double scale = sim.operators().mass * v.cwiseAbs().sum();
    sim.step(200);
    CHECK(sim.damage().maxCoeff() > 0.95);  // damage really evolved
    const auto P = sim.momentum();
    for (int k = 0; k < sim.dim(); ++k) CHECK(std::abs(P[k] - P0[k]) <= 1e-12 * scale);
  }
}

#if LPM_COUNT_ALLOCATIONS
TEST_CASE("the allocation counter sees allocations (so the next test can fail)") {
  std::vector<double>* keep = nullptr;
  const long n = allocations_during([&] { keep = new std::vector<double>(100, 1.0); });
  CHECK(n >= 2);  // the vector object and its buffer
  delete keep;
  Vec* eigen_vec = nullptr;
  CHECK(allocations_during([&] { eigen_vec = new Vec(Vec::Zero(1000)); }) >= 1);
  delete eigen_vec;
  void* raw = nullptr;
  CHECK(allocations_during([&] { raw = std::malloc(64); }) == 1);
  std::free(raw);
}

TEST_CASE("no heap allocation inside a step, 1 and 2 threads, 2D and 3D, every phase") {
  const double a = 1e-3;
  for (int threads : {1, 2}) {
    lpm::set_threads(threads);
    for (int dim : {2, 3}) {
      CAPTURE(threads);
      CAPTURE(dim);
      // A scene with every phase: velocity ramp, a traction function, damage, a crack tracker.
      Body body = dim == 2 ? damaging_plate(40, 1.0)
                           : block_body(Model::ThreeD, lpm::test::concrete(true), a, 14, 12, 12);
      if (dim == 3) {
        Lattice& l = body.lattice();
        const SetId top = l.add_set([&](const double* x) { return x[1] > 11 * a; });
        const SetId right = l.add_set([&](const double* x) { return x[0] > 13 * a; });
        body.velocity_bc(top, 1, ramp(2.0, 5e-6));
        body.traction_bc(right, 0, TimeFunction([](double t) { return 1e6 * std::min(t / 5e-6, 1.0); }));
      }
      const SetId everything = body.lattice().add_set([](const double*) { return true; });
      Simulation sim(std::move(body));
      sim.add_crack_tracker("tip", {0, 0, 0}, everything);
      sim.step(5);  // warm-up: thread pools and first-touch buffers
      const long n = allocations_during([&] { sim.step(20); });
      CHECK(n == 0);
      CHECK(sim.damage().maxCoeff() > 0.0);  // the damage phase did real work
    }
    // "isotropic": each particle's H_S and crack normal set at its onset, inside the step.
    SimulationOptions iso;
    iso.regularization = Regularization::Isotropic;
    Simulation sim(damaging_plate(40, 1.0), iso);
    sim.step(5);
    const auto onsets = [&] { return (sim.crack_normal().array() != 0.0).count(); };
    const auto before = onsets();
    CHECK(allocations_during([&] { sim.step(20); }) == 0);
    CHECK(onsets() > before);  // particles reached their onset in the counted steps
  }
  lpm::set_threads(1);
}

TEST_CASE("far-field skip: its partial steps allocate nothing, 1 and 2 threads, 2D and 3D") {
  for (int threads : {1, 2})
    for (int dim : {2, 3}) {
      CAPTURE(threads);
      CAPTURE(dim);
      SimulationOptions o;
      o.skip_far_field = true;
      lpm::test::on_threads(threads, [&] {
        Simulation sim(lpm::test::wedged_body(dim), o);
        sim.step(2);  // warm-up: thread pools, first-touch buffers
        const double skipped = sim.damage_skipped() * sim.step_count();  // in particle-steps / N
        CHECK(allocations_during([&] { sim.step(10); }) == 0);
        CHECK(sim.damage_skipped() * sim.step_count() > skipped);  // the counted steps skipped some
      });
    }
}

#endif  // LPM_COUNT_ALLOCATIONS

TEST_CASE("1 vs 2 threads: a damaging run gives the same results") {
  // parallel.hpp: chunk boundaries are multiples of 64 whatever the thread count, and the
  // sparse products are row-parallel, so results should even be bitwise equal; 1e-12
  // relative is checked, which any race or order change would exceed. 70 x 70 particles: every kernel splits into several chunks and
  // the sparse products pass Eigen's threshold for going parallel.
  std::vector<Vec> u, v;
  std::vector<Arr> D;
  for (int threads : {1, 2}) {
    lpm::set_threads(threads);
    CHECK(lpm::threads() == threads);
    Simulation sim(damaging_plate(70, 2.0));
    sim.step(60);  // the front crosses 48 cells; damage near the driven edges is full by step 25
    u.push_back(sim.displacement());
    v.push_back(sim.velocity());
    D.push_back(sim.damage());
  }
  lpm::set_threads(1);
  CHECK(D[0].maxCoeff() > 0.95);
  CHECK(lpm::test::rel_diff(u[1], u[0]) <= 1e-12);
  CHECK(lpm::test::rel_diff(v[1], v[0]) <= 1e-12);
  CHECK(lpm::test::rel_diff(D[1].matrix(), D[0].matrix()) <= 1e-12);
}

TEST_CASE("step counts past 2^53 and tracker origins outside the body are refused") {
  Simulation sim(block_body(Model::PlaneStress, lpm::test::concrete(true), 1e-3, 10, 5));
  // 1e300 s is ~5e305 steps: the cast to Index gave a negative count, a run of 0 steps.
  CHECK_THROWS_WITH_AS(sim.steps_until(1e300), doctest::Contains("a run takes at most 2^53"),
                       Error);
  CHECK_THROWS_WITH_AS(sim.steps_until(1e13), doctest::Contains("t_end = 1e+13 s lies"), Error);
  {
    // A count past 2^53 ran (for ever): a boundary function that throws after t = 0 ends
    // such a run at its first step, with another message.
    Body body = block_body(Model::PlaneStress, lpm::test::concrete(true), 1e-3, 10, 5);
    const SetId top = body.lattice().add_set([](const double* x) { return x[1] > 4e-3; });
    body.velocity_bc(top, 1, TimeFunction([](double t) {
                       if (t > 0) throw Error("a step ran");
                       return 0.0;
                     }));
    Simulation stepping(std::move(body));
    CHECK_THROWS_WITH_AS(stepping.step(kMaxSteps + 1),
                         doctest::Contains("goes past the most steps"), Error);
    CHECK(stepping.step_count() == 0);
  }
  CHECK(sim.steps_until(1e-6) == static_cast<Index>(std::ceil(1e-6 / sim.dt() - 1e-9)));
  CHECK(sim.step_count() == 0);
  const SetId all = sim.add_set([](const double*) { return true; });
  // The box is [0, 0.01] x [0, 0.005]: an origin at 7 m made a first tip move of 7 m.
  for (const std::array<double, 3> origin : {std::array<double, 3>{7.0, 0.0025, 0},
                                             {0.005, -1e-3, 0},
                                             {NAN, 0.0025, 0},
                                             {0.005, INFINITY, 0}})
    CHECK_THROWS_AS(sim.add_crack_tracker("t", origin, all), OptionError);
  CHECK(sim.crack_tracker_count() == 0);
  CHECK(sim.add_crack_tracker("edge", {0.01, 0.0, 0.0}, all) == 0);  // on the box's corner
}

}  // TEST_SUITE

TEST_SUITE("verification") {

// The wave-arrival measurement of the "simulation" suite, as a function.
double arrival_time(Model model, int nx, int ny, int nz, int probe_cells, double v0) {
  const double a = 1e-3;
  Body body = block_body(model, lpm::test::steel(), a, nx, ny, nz);
  const int d = dimension(model);
  const SetId left = body.lattice().add_set([&](const double* x) { return x[0] < a; });
  body.velocity_bc(left, 0, v0);
  const Lattice lattice = body.lattice();
  Index probe = -1;
  for (Index i = 0; i < lattice.count(); ++i)
    if (lpm::test::cell_of(lattice, i, 0) == probe_cells && lpm::test::cell_of(lattice, i, 1) == ny / 2 &&
        (d == 2 || lpm::test::cell_of(lattice, i, 2) == nz / 2))
      probe = i;
  REQUIRE(probe >= 0);
  const double c = wave_speeds(body.material(), model).longitudinal;
  Simulation sim(std::move(body), elastic_options());
  double previous = 0.0;
  while (sim.time() < 1.15 * probe_cells * a / c) {
    sim.step();
    const double vx = sim.velocity()[d * probe];
    if (vx >= 0.5 * v0) return sim.time() - sim.dt() * (1.0 - (0.5 * v0 - previous) / (vx - previous));
    previous = vx;
  }
  return -1.0;
}

TEST_CASE("3D: a plane longitudinal wave reaches a probe at distance / c_d") {
  // As the 2D test: the release from the edges of the driven face reaches the centre line at
  // sqrt(40^2 + 25.5^2) Dp = 1.19 x 40 Dp, after the half-level of the front. Tolerance 2%
  // (the 3D front spreads more than the 2D one: +1.8% at 32 Dp, falling with distance).
  const double t = arrival_time(Model::ThreeD, 64, 51, 51, 40, 0.1);
  const double expected = 40e-3 / wave_speeds(lpm::test::steel(), Model::ThreeD).longitudinal;
  MESSAGE("arrival " << t << " s, d / c_d = " << expected << " s");
  CHECK(t == doctest::Approx(expected).epsilon(0.02));
}

TEST_CASE("2D: the wave-arrival error shrinks with the distance travelled") {
  // The front's dispersive spread grows like t^(1/3) (lattice dispersion), so the relative
  // offset of its half-level falls like d^(-2/3): from 60 to 120 Dp by 2^(2/3) = 1.6. Checked
  // as a decrease by at least 1.3 (the offset also contains a distance-independent part from
  // the first cell).
  const double c = wave_speeds(lpm::test::steel(), Model::PlaneStress).longitudinal;
  const double e60 = arrival_time(Model::PlaneStress, 100, 81, 1, 60, 0.1) / (60e-3 / c) - 1.0;
  const double e120 = arrival_time(Model::PlaneStress, 170, 161, 1, 120, 0.1) / (120e-3 / c) - 1.0;
  MESSAGE("relative arrival error: d = 60 Dp: " << e60 << ", d = 120 Dp: " << e120);
  CHECK(std::abs(e120) < std::abs(e60) / 1.3);
}

}  // TEST_SUITE

namespace {
// A steel plate (Dp = 0.5 mm) with a damaged notch band, stretched at 2000 /s across it:
// damage grows from the notch after ~5 us (the accuracy scene of bench/lpm_bench.cpp).
std::unique_ptr<Simulation> stretched_notched_plate(double dt_scale, SimulationOptions::DamageAt at,
                                                    bool damage = true) {
  const double a = 0.5e-3;
  const int nx = 200, ny = 100;
  Body body(Lattice(2, a, {0, 0, nx * a, ny * a}), lpm::test::steel(true), Model::PlaneStress, 1e-3);
  SimulationOptions opt;
  opt.damage = damage;
  opt.dt_safety = 0.8 * dt_scale;
  opt.damage_at = at;
  // The paper's l* = Dp: the measured errors quoted below are for it.
  opt.regularization = lpm::Regularization::Paper;
  auto sim = std::make_unique<Simulation>(std::move(body), opt);
  const Vec& X = sim->body().lattice().reference_position();
  const double yc = 0.5 * ny * a;
  Vec v = Vec::Zero(sim->operators().dofs);
  Arr D = Arr::Zero(sim->particles());
  for (Index p = 0; p < sim->particles(); ++p) {
    v[2 * p + 1] = 2000.0 * (X[2 * p + 1] - yc);
    if (std::abs(X[2 * p + 1] - yc) < 0.5 * a + 1e-12 && X[2 * p] < 0.2 * nx * a) D[p] = 1.0;
  }
  sim->set_velocity(v);
  if (damage) sim->set_damage(D);
  return sim;
}
}  // namespace

TEST_CASE("damage_at = Midpoint: one fused phase, the elastic path unchanged, damage converging with dt") {
  using At = SimulationOptions::DamageAt;
  auto end = stretched_notched_plate(1.0, At::StepEnd);
  auto mid = stretched_notched_plate(1.0, At::Midpoint);
  CHECK(has(end->phase_names(), "damage"));
  CHECK_FALSE(has(mid->phase_names(), "damage"));
  CHECK(has(mid->phase_names(), "forces_damage"));
  CHECK_FALSE(has(mid->phase_names(), "forces"));
  // Below the strength the two orders do the same arithmetic on the force path: equal to the
  // last bit (the first 1 us: strain 0.002, no particle past the strength 1.9 GPa yet; only
  // the notch band's D = 1).
  const double notch = end->damage().sum();
  end->run_until(1e-6);
  mid->run_until(1e-6);
  REQUIRE(end->damage().sum() == notch);
  CHECK((end->damage() - mid->damage()).abs().maxCoeff() == 0.0);
  CHECK(lpm::test::rel_diff(end->displacement(), mid->displacement()) == 0.0);
  // Past the strength the damage differs by O(dt) and both orders converge to one limit.
  // Reference: the step-end order at dt/16. Step-end is first order in dt (damage lags the
  // force by half a step): bench/lpm_bench accuracy measured -8.6% at dt, -0.8% at dt/8 for
  // the sum of D on a 200 x 100 plate; the midpoint order +1.8% and +0.8%. Here: both within
  // 3% of the reference at dt/8, and the midpoint order at dt at least twice as close as the
  // step-end order at dt (measured: -11.7% and +2.4% at dt, -1.1% and +1.2% at dt/8).
  // The sum counts the damage grown past the notch band's initial D = 1.
  const double t_end = 10e-6;
  auto ref = stretched_notched_plate(1.0 / 16, At::StepEnd);
  const double initial = ref->damage().sum();
  ref->run_until(t_end);
  const double ref_sum = ref->damage().sum() - initial;
  REQUIRE(ref_sum > 10.0);  // damage has grown over more than ten particles' worth
  auto err = [&](double scale, At at) {
    auto s = stretched_notched_plate(scale, at);
    s->run_until(t_end);
    return (s->damage().sum() - initial) / ref_sum - 1.0;
  };
  const double end1 = err(1.0, At::StepEnd), mid1 = err(1.0, At::Midpoint);
  const double end8 = err(0.125, At::StepEnd), mid8 = err(0.125, At::Midpoint);
  MESSAGE("sum D error at dt: step_end ", end1, ", midpoint ", mid1, "; at dt/8: ", end8, ", ", mid8);
  CHECK(std::abs(end8) < 0.03);
  CHECK(std::abs(mid8) < 0.03);
  CHECK(std::abs(mid1) < 0.5 * std::abs(end1));
}

TEST_CASE("energy() after a step sums the damage phase's elongations: a fresh computation's bits") {
  // In the paper's order the damage phase leaves dl = B u_{m+1} and S = C dl, and energy()
  // sums those instead of doing B u again (Simulation::elongations_fresh_). Its strain energy
  // must be that of a fresh InternalForce at the same u and damage, to the last bit: after
  // steps of a fracture run, after set_displacement (which must not leave the old dl), and in
  // the midpoint order (whose last dl is u_{m+1/2}'s, so energy() recomputes).
  using At = SimulationOptions::DamageAt;
  for (At at : {At::StepEnd, At::Midpoint}) {
    for (bool tension_only : {false, true}) {
      CAPTURE(static_cast<int>(at));
      CAPTURE(tension_only);
      auto sim = stretched_notched_plate(1.0, at);
      if (tension_only) {  // the option is the simulation's: rebuild with it
        SimulationOptions opt = sim->options();
        opt.tension_only_damage = true;
        const Vec v = sim->velocity();
        const Arr D = sim->damage();
        sim = std::make_unique<Simulation>(Body(sim->body()), opt);
        sim->set_velocity(v);
        sim->set_damage(D);
      }
      InternalForce fresh(sim->operators());
      fresh.set_tension_only(tension_only);
      const auto check_against_fresh = [&] {
        fresh.set_damage(sim->damage());
        const double W = sim->energy().strain;
        CHECK(W > 0.0);
        CHECK(W == fresh.strain_energy(sim->displacement()));
        CHECK(sim->energy().strain == W);  // asked twice: the same
      };
      sim->run_until(6e-6);
      CHECK(sim->damage().maxCoeff() > 0.0);
      check_against_fresh();
      sim->set_displacement(1.01 * sim->displacement());
      check_against_fresh();
      sim->step(3);
      check_against_fresh();
    }
  }
}

TEST_CASE("stress() after a step is P f0 at u: a fresh computation's bits") {
  // The damage phase keeps the stress in registers (raise_history_from_f0), so stress()
  // forms P f0 from the f0 the phase wrote, or, after energy() in the midpoint order, f0 from
  // the dl and S that energy() left. Each must be the stress of a fresh
  // InternalForce and particle_stress at the same u, to the last bit: after steps of a
  // fracture run in both orders (damage growing beyond the preset notch, so D differs from
  // step to step), after energy() (which leaves dl, S of u behind in the midpoint order, where
  // the step's are u_{m+1/2}'s), after set_displacement, and for a 3D block.
  using At = SimulationOptions::DamageAt;
  const auto fresh_stress = [](Simulation& sim) {
    InternalForce fresh(sim.operators());
    Vec f0(sim.operators().bonds), sigma(sim.operators().voigt * sim.particles());
    fresh.undamaged_bond_forces(sim.displacement(), f0);
    particle_stress(sim.operators(), f0, sigma);
    return to_voigt_rows(sigma, sim.operators().voigt, sim.particles(), &sim.damage());
  };
  for (At at : {At::StepEnd, At::Midpoint}) {
    CAPTURE(static_cast<int>(at));
    auto sim = stretched_notched_plate(1.0, at);
    const Arr notch = sim->damage();
    sim->run_until(6e-6);
    CHECK((sim->damage() > notch).count() > 10);  // the crack grew from the notch
    const Vec s = sim->stress();
    CHECK(s.cwiseAbs().maxCoeff() > 0.0);
    CHECK(s == fresh_stress(*sim));
    sim->step(1);
    CHECK(sim->energy().strain > 0.0);  // energy() first, then the stress of the same u
    CHECK(sim->stress() == fresh_stress(*sim));
    sim->set_displacement(1.01 * sim->displacement());
    CHECK(sim->stress() == fresh_stress(*sim));
    sim->step(2);
    CHECK(sim->stress() == fresh_stress(*sim));
  }
  {
    SimulationOptions opt;
    opt.damage = true;
    Simulation sim(lpm::test::block_body(Model::ThreeD, lpm::test::steel(true), 0.5e-3, 12, 11, 10),
                   opt);
    auto rng = lpm::test::seeded_rng(5);
    sim.set_velocity(lpm::test::random_vec(sim.dofs(), rng, -5.0, 5.0));
    sim.step(5);
    CHECK(sim.stress().cwiseAbs().maxCoeff() > 0.0);
    CHECK(sim.stress() == fresh_stress(sim));
  }
}

TEST_CASE("the step's incremental damage: D is Eq. 5 of the history everywhere, and the force is set_damage's") {
  // The damage phase updates D and k (1 - D_b) only where sigma_t passed the strength in the
  // step. After a fracture run, the whole field must still be Eq. 5 of the history (bit for
  // bit: one scalar law), and the force that of the full damaged stiffness of that field.
  using At = SimulationOptions::DamageAt;
  for (At at : {At::StepEnd, At::Midpoint}) {
    auto sim = stretched_notched_plate(1.0, at);
    const Arr notch = sim->damage();
    sim->run_until(10e-6);
    const Arr& D = sim->damage();
    const Arr& st = sim->stress_history();
    const DamageLaw& law = *sim->damage_law();
    Index grown = 0, checked = 0;
    for (Index p = 0; p < sim->particles(); ++p) {
      if (notch[p] == 1.0) continue;  // set by the user: kept as set
      ++checked;
      if (D[p] != law.damage(st[p])) {
        FAIL_CHECK("particle " << p << ": D = " << D[p] << ", Eq. 5 of sigma_t = " << law.damage(st[p]));
        break;
      }
      grown += D[p] > 0;
    }
    CHECK(checked > 0);
    CHECK(grown > 10);  // damage did grow past the notch
    InternalForce full(sim->operators());
    full.set_damage(D);
    Vec F(sim->operators().dofs);
    full.compute(sim->displacement(), F);
    CHECK((F - sim->internal_force()).cwiseAbs().maxCoeff() == 0.0);
  }
}

TEST_CASE("a band of a lattice is no body to simulate: its ghost layers are not its own") {
  // Lattice::band holds one layer of the neighbouring processes' particles on each side
  // (docs/ARCHITECTURE.md, "Distributed runs"); simulated as it stands they would be free
  // edges of extra particles. Only its part (distribute) is simulated.
  Body band(Lattice::band(2, 1e-3, {0, 0, 4e-3, 4e-3}, 1, 3), lpm::test::steel(),
            Model::PlaneStress);
  CHECK_THROWS_WITH_AS(Simulation(std::move(band)), doctest::Contains("simulate its part"),
                       lpm::Error);
}

TEST_CASE("a body numbered with another axis slowest runs the same fracture, to round-off") {
  // Lattice's slowest axis changes only the numbering (tests/engine/model/test_lattice.cpp),
  // so the run is the same physics with its sums in another order: dynamic branching's
  // plate (docs/benchmarks.md §2) at 2 mm, 300 steps (60 µs: the crack has started), fields
  // matched by position. Why 1e-9 of the scale (1e-8 for D): round-off of ~1e-16 per step
  // grows through the explicit steps and the damage law, far below it; a wrongly numbered
  // bond or set moves the fields by 1e-3 or more (a precrack cut by the bonds' numbering
  // through its end point, one bond more, gave 0.8 of the scale).
  const double dp = 2e-3;
  const auto run = [&](int slowest) {
    Body body =
        lpm::test::crack_branching_plate(Lattice(2, dp, {0, 0, 0.100, 0.040}, slowest), 2e6);
    SimulationOptions o;
    o.damage = true;
    auto sim = std::make_unique<Simulation>(std::move(body), o);
    sim->step(300);
    return sim;
  };
  const auto a = run(-1), b = run(0);
  REQUIRE(a->dt() == b->dt());
  REQUIRE(a->damage().maxCoeff() > 0.5);  // past initiation
  const Vec& Xa = a->body().lattice().reference_position();
  const Vec& Xb = b->body().lattice().reference_position();
  const auto key = [](const Vec& X, Index q) {
    return std::pair<long, long>{std::lround(X[2 * q] * 1e5), std::lround(X[2 * q + 1] * 1e5)};
  };
  std::map<std::pair<long, long>, Index> where;
  for (Index q = 0; q < b->particles(); ++q) where[key(Xb, q)] = q;
  REQUIRE(static_cast<Index>(where.size()) == a->particles());
  double du = 0, dD = 0;
  const double scale = a->displacement().cwiseAbs().maxCoeff();
  for (Index q = 0; q < a->particles(); ++q) {
    const Index p = where.at(key(Xa, q));
    for (int c = 0; c < 2; ++c)
      du = std::max(du, std::abs(a->displacement()[2 * q + c] - b->displacement()[2 * p + c]));
    dD = std::max(dD, std::abs(a->damage()[q] - b->damage()[p]));
  }
  CHECK(a->operators().bonds == b->operators().bonds);
  CHECK(du <= 1e-9 * scale);  // 3e-13 measured
  CHECK(dD <= 1e-8);          // 2e-10 measured: Eq. 5 is steep in the history near the strength
  CHECK(a->energy().strain == doctest::Approx(b->energy().strain).epsilon(1e-9));
}
