// What a run reports: energies, momentum, reactions (Eq. 4 stress summed over a set),
// constraint forces, and the crack tracker of Fig. 3 with Eqs. 11-12.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "engine/dynamics/diagnostics.hpp"
#include "engine/dynamics/simulation.hpp"
#include "../support.hpp"

using namespace lpm;
using lpm::test::block_body;
using lpm::test::elastic_options;

TEST_SUITE("diagnostics") {

TEST_CASE("kinetic and strain energy, and momentum, from their definitions") {
  // Energies: K = 1/2 m |v|^2 with m = rho V for every particle; strain = 1/2 u^T K(D) u =
  // -1/2 u . F(u) (docs/theory.md §2). Momentum m sum v. Tolerance: round-off of sums.
  auto rng = lpm::test::seeded_rng(99);
  for (Model model : {Model::PlaneStress, Model::ThreeD}) {
    CAPTURE(to_string(model));
    Body body = model == Model::ThreeD ? block_body(model, lpm::test::steel(), 1e-3, 4, 3, 3)
                                       : block_body(model, lpm::test::steel(), 1e-3, 7, 5, 1, {0, 0, 0}, 0.01);
    const double m = body.material().rho * body.particle_volume();
    Simulation sim(std::move(body), elastic_options());
    const Index n = sim.operators().dofs;
    const Vec v = lpm::test::random_vec(n, rng, -2.0, 3.0);
    const Vec u = lpm::test::random_vec(n, rng, -1e-6, 1e-6);
    sim.set_velocity(v);
    sim.set_displacement(u);
    sim.set_damage(lpm::test::random_arr(sim.particles(), rng, 0.0, 0.9));
    const Energies e = sim.energy();
    CHECK(e.kinetic == doctest::Approx(0.5 * m * v.squaredNorm()).epsilon(1e-13));
    Vec F;
    sim.internal_force(u, F);
    CHECK(e.strain == doctest::Approx(-0.5 * u.dot(F)).epsilon(1e-12));
    CHECK(e.strain > 0.0);
    CHECK(e.external_work == 0.0);
    const auto P = sim.momentum();
    const int d = sim.dim();
    for (int k = 0; k < d; ++k) {
      double sum = 0.0;
      for (Index i = 0; i < sim.particles(); ++i) sum += v[d * i + k];
      CHECK(P[k] == doctest::Approx(m * sum).epsilon(1e-12).scale(m * v.cwiseAbs().sum() * 1e-3));
    }
    if (d == 2) CHECK(P[2] == 0.0);
  }
}

TEST_CASE("reaction: sum over a set of (1 - D) sigma_aa times Dp t, closed form for a uniform strain") {
  // The patch test gives sigma = C eps two layers in; a set of such particles then reacts
  // with sum (1 - D_p) (C eps)_aa Dp t (Eq. 4 and the paper's Sigma_G sigma_xx dA).
  auto rng = lpm::test::seeded_rng(4242);
  const double a = 1e-3, t_h = 0.025;
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), a, 9, 8, 1, {0, 0, 0}, t_h);
  const Lattice lattice = body.lattice();
  // The interior of the column x = 4.5 mm.
  const SetId column = body.lattice().add_set([&](const double* x) {
    return std::abs(x[0] - 4.5 * a) < 0.1 * a && x[1] > 2 * a && x[1] < 6 * a;
  });
  const Material mat = body.material();
  Simulation sim(std::move(body), elastic_options());
  const double exx = 2e-4, eyy = -1e-4, gxy = 1.5e-4;
  Vec u(sim.operators().dofs);
  for (Index i = 0; i < sim.particles(); ++i) {
    const double x = lattice.reference_position()[2 * i], y = lattice.reference_position()[2 * i + 1];
    u[2 * i] = exx * x + 0.5 * gxy * y;
    u[2 * i + 1] = eyy * y + 0.5 * gxy * x;
  }
  sim.set_displacement(u);
  const Arr D = lpm::test::random_arr(sim.particles(), rng, 0.0, 1.0);
  sim.set_damage(D);
  double C[9];
  hooke_matrix(mat, Model::PlaneStress, C);
  const double sxx = C[0] * exx + C[1] * eyy, syy = C[3] * exx + C[4] * eyy;
  double intact = 0.0;
  const auto& members = sim.body().lattice().set(column);
  CHECK(members.size() == 4);
  for (Index p : members) intact += 1 - D[p];
  // Tolerance: the patch test's 1e-10 bound on sigma, summed over 4 particles.
  CHECK(sim.reaction(column, 0) == doctest::Approx(intact * sxx * a * t_h).epsilon(1e-10));
  CHECK(sim.reaction(column, 1) == doctest::Approx(intact * syy * a * t_h).epsilon(1e-10));
  CHECK_THROWS_WITH_AS(sim.reaction(column, 2), doctest::Contains("2"), lpm::Error);
  CHECK_THROWS_WITH_AS(sim.reaction(column + 9, 0), doctest::Contains(std::to_string(column + 9).c_str()), lpm::Error);
}

TEST_CASE("constraint_force is the momentum the velocity conditions put in, step by step") {
  // Internal forces cancel, so with no tractions the momentum change over a step is dt times
  // the sum of the constraint forces. Tolerance: round-off relative to the step's impulse.
  const double a = 1e-3;
  Body body = block_body(Model::PlaneStress, lpm::test::steel(), a, 12, 6);
  const SetId left = body.lattice().add_set([&](const double* x) { return x[0] < a; });
  const SetId right = body.lattice().add_set([&](const double* x) { return x[0] > 11 * a; });
  body.velocity_bc(left, 0, ramp(3.0, 1e-6));  // condition 0: drives
  body.fix(right, 0);                          // condition 1: holds
  Simulation sim(std::move(body), elastic_options());
  double worst = 0.0;
  for (int s = 0; s < 80; ++s) {
    const double P0 = sim.momentum()[0];
    sim.step();
    const double dP = sim.momentum()[0] - P0;
    const double impulse = sim.dt() * (sim.constraint_force(0) + sim.constraint_force(1));
    const double scale = sim.dt() * (std::abs(sim.constraint_force(0)) + std::abs(sim.constraint_force(1)));
    worst = std::max(worst, std::abs(dP - impulse) / scale);
  }
  CHECK(worst < 1e-10);
  // The wave reaches the fixed end after ~11 Dp / c_l, i.e. within 80 steps at dt = 0.8 Dp/c_l.
  CHECK(sim.constraint_force(1) != 0.0);
  CHECK_THROWS_AS(sim.constraint_force(2), lpm::Error);
}

TEST_CASE("crack tracker: the farthest fully damaged particle, path length and speed (Eqs. 11-12)") {
  // Particles on a plane; origin at (0.5, 0). Region excludes particle 9.
  const int dim = 2;
  Vec X(2 * 10);
  for (int i = 0; i < 10; ++i) {
    X[2 * i] = i;
    X[2 * i + 1] = 0.0;
  }
  X[2 * 6] = 5.0;  // particle 6 sits above particle 5
  X[2 * 6 + 1] = 3.0;
  std::vector<Index> region = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  CrackTrackerOptions options;
  options.dt = 1.0;  // updates at t = 1, 2, ... (the fit is checked further down)
  options.speed_window = 1.0;
  options.path_spacing = 0.0;  // every tip position a vertex: the path is Eq. 12's
  CrackTracker tracker("upper", {0.5, 0.0, 0.0}, region, options);
  CHECK(tracker.name() == "upper");
  Arr D = Arr::Zero(10);
  tracker.set_time(1.0);
  tracker.update(X, dim, D);
  CHECK_FALSE(tracker.initiated());
  CHECK(tracker.length() == 0.0);
  CHECK(tracker.tip()[0] == 0.5);
  CHECK(std::isnan(tracker.initiation_time()));

  D[3] = 0.95;  // exactly the threshold counts as fully damaged (paper: D >= 0.95)
  D[2] = 0.99;
  tracker.set_time(2.0);
  tracker.update(X, dim, D);
  CHECK(tracker.initiated());
  CHECK(tracker.initiation_time() == 2.0);
  CHECK(tracker.tip()[0] == 3.0);
  CHECK(tracker.length() == doctest::Approx(2.5));  // |r_1 - r_0| with r_0 the origin
  CHECK(tracker.distance() == doctest::Approx(2.5));

  D[5] = 1.0;
  D[7] = 0.94;  // below the threshold
  D[9] = 1.0;   // outside the region
  tracker.set_time(3.0);
  tracker.update(X, dim, D);
  CHECK(tracker.tip()[0] == 5.0);
  CHECK(tracker.length() == doctest::Approx(4.5));

  D[6] = 0.97;  // (5, 3): farther from the origin than (5, 0)
  tracker.set_time(4.0);
  tracker.update(X, dim, D);
  CHECK(tracker.tip()[0] == 5.0);
  CHECK(tracker.tip()[1] == 3.0);
  CHECK(tracker.length() == doctest::Approx(7.5));  // Eq. 12: sum of |r_{n+1} - r_n|
  CHECK(tracker.distance() == doctest::Approx(std::hypot(4.5, 3.0)));
  // Nothing new: the tip stays.
  tracker.update(X, dim, D);
  CHECK(tracker.length() == doctest::Approx(7.5));

  // Eq. 11 over windows: (length change) / (time change) since the previous sample.
  CHECK(tracker.sample_speed(5.0) == doctest::Approx(7.5 / 5.0));
  CHECK(tracker.sample_speed(6.0) == doctest::Approx(0.0));
  D[8] = 1.0;
  tracker.update(X, dim, D);  // (8, 0): distance 7.5 > 5.41; step sqrt(9 + 9)
  CHECK(tracker.length() == doctest::Approx(7.5 + std::sqrt(18.0)));
  CHECK(tracker.sample_speed(8.0) == doctest::Approx(std::sqrt(18.0) / 2.0));
  // path_spacing = 0 keeps every tip position: the resampled path is the Eq. 12 path, bit
  // for bit (the same sums in the same order).
  CHECK(tracker.path_length() == tracker.length());
}

namespace {

// A straight band of half-width h (lateral |n . (x - o)| <= h) from the origin o along the
// unit vector (cos theta, sin theta) on a square lattice: the along coordinate of each band
// particle, or -1 outside the band.
std::vector<double> band_coordinates(const Lattice& lattice, std::array<double, 3> o, double theta,
                                     double h) {
  const Vec& X = lattice.reference_position();
  const double c = std::cos(theta), s = std::sin(theta);
  std::vector<double> along(static_cast<std::size_t>(lattice.count()), -1.0);
  for (Index p = 0; p < lattice.count(); ++p) {
    const double dx = X[2 * p] - o[0], dy = X[2 * p + 1] - o[1];
    const double a = c * dx + s * dy, l = -s * dx + c * dy;
    if (a >= 0 && std::abs(l) <= h * (1 + 1e-12)) along[static_cast<std::size_t>(p)] = a;
  }
  return along;
}

std::vector<Index> all_particles(const Lattice& lattice) {
  std::vector<Index> r(static_cast<std::size_t>(lattice.count()));
  for (Index p = 0; p < lattice.count(); ++p) r[static_cast<std::size_t>(p)] = p;
  return r;
}

// Least-squares slope error bound for samples whose error about a line stays within ±E:
// |b - b_true| <= E sum |t_i - tm| / sum (t_i - tm)^2 (the slope is sum (t_i - tm) L_i /
// sum (t_i - tm)^2, linear in L).
double slope_error_bound(double E, double t_first, double dt, int n) {
  double tm = 0;
  for (int i = 0; i < n; ++i) tm += t_first + i * dt;
  tm /= n;
  double sa = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double d = t_first + i * dt - tm;
    sa += std::abs(d);
    s2 += d * d;
  }
  return E * sa / s2;
}

}  // namespace

TEST_CASE("resampled path: a band 2-3 particles wide at 0, 30 and 70 degrees") {
  // A band grown step by step: particle p of the band becomes fully damaged at step
  // along_p / (v dt) plus a seeded random delay of up to 8 steps (a ragged front 2 Dp deep,
  // as near a real tip), so the farthest particle hops across the band.
  //
  // Bounds (CrackTracker, diagnostics.hpp), for vertices and tip inside the band (lateral
  // spread w = 2h) and the origin on its axis: the path is at least the along coordinate of
  // the tip, which is within h of the true length (the farthest along coordinate); each
  // segment exceeds its along advance by at most sqrt(s'^2 + w^2) - s', where s' = s - h
  // because a vertex s farther from the origin may be up to h less far along; the partial
  // segment adds at most w. So  -h <= path - true <= N (sqrt(s'^2 + w^2) - s') + w  with N =
  // (true + h) / s vertices.
  const double a = 1e-3, h = 1.0 * a, w = 2 * h, s = 5 * a, vdt = 0.25 * a;
  const double sp = s - h, per_vertex = std::sqrt(sp * sp + w * w) - sp;
  auto rng = lpm::test::seeded_rng(20240611);
  std::uniform_real_distribution<double> delay(0.0, 8.0);
  const Lattice lattice = lpm::test::block_lattice(2, a, 90, 90);
  for (double degrees : {0.0, 30.0, 70.0}) {
    CAPTURE(degrees);
    const std::array<double, 3> o{10 * a, 10.5 * a, 0};  // in a gap between rows at 0 degrees
    const auto along = band_coordinates(lattice, o, degrees * M_PI / 180, h);
    std::vector<double> fail_step(along.size(), 1e300);
    for (std::size_t p = 0; p < along.size(); ++p)
      if (along[p] >= 0) fail_step[p] = along[p] / vdt + delay(rng);
    CrackTrackerOptions opt;
    opt.path_spacing = s;
    opt.dt = 1e-7;
    opt.speed_window = 20 * opt.dt;
    CrackTracker tracker("band", o, all_particles(lattice), opt);
    Arr D = Arr::Zero(lattice.count());
    double true_length = 0, worst_over = -1e300, worst_under = 1e300;
    bool inside = true;
    for (int k = 1; k <= 240; ++k) {  // 240 steps: a band 60 Dp long
      for (std::size_t p = 0; p < along.size(); ++p)
        if (fail_step[p] <= k && D[static_cast<Index>(p)] == 0) {
          D[static_cast<Index>(p)] = 1.0;
          true_length = std::max(true_length, along[p]);
        }
      tracker.set_time(k * opt.dt);
      tracker.update(lattice.reference_position(), 2, D);
      if (!tracker.initiated()) continue;
      const double N = std::floor((true_length + h) / s);
      const double err = tracker.path_length() - true_length;
      worst_over = std::max(worst_over, err / a);
      worst_under = std::min(worst_under, err / a);
      inside = inside && err >= -h && err <= N * per_vertex + w;
    }
    const double N = std::floor((true_length + h) / s);
    MESSAGE(degrees << " deg: true " << true_length / a << " Dp, path " << tracker.path_length() / a
                    << " Dp (error " << worst_under << " .. " << worst_over << " Dp, bound -1 .. "
                    << (N * per_vertex + w) / a << "), Eq. 12 " << tracker.length() / a << " Dp");
    CHECK(true_length > 55 * a);  // the band did grow about 60 Dp
    CHECK(inside);
    // The Eq. 12 path counts every hop across the band: it is past that bound.
    CHECK(tracker.length() - true_length > N * per_vertex + w);
  }
}

TEST_CASE("resampled path: a one-particle row is its exact length") {
  // Along a row the tip never moves sideways: every measure is the distance from the origin
  // (round-off of a sum of ~10 terms: 1e-14 relative).
  const double a = 1e-3;
  const Lattice lattice = lpm::test::block_lattice(2, a, 40, 3);
  const std::array<double, 3> o{0.0, 1.5 * a, 0.0};
  CrackTrackerOptions opt;
  opt.path_spacing = 5 * a;
  opt.dt = 1.0;
  opt.speed_window = 1.0;
  CrackTracker tracker("row", o, all_particles(lattice), opt);
  Arr D = Arr::Zero(lattice.count());
  const Vec& X = lattice.reference_position();
  for (int k = 1; k <= 37; ++k) {
    for (Index p = 0; p < lattice.count(); ++p)
      if (std::abs(X[2 * p + 1] - o[1]) < 0.1 * a && X[2 * p] < (k + 0.1) * a) D[p] = 1.0;
    tracker.set_time(k);
    tracker.update(X, 2, D);
    CHECK(tracker.path_length() == doctest::Approx(tracker.distance()).epsilon(1e-14));
    CHECK(tracker.length() == doctest::Approx(tracker.distance()).epsilon(1e-14));
  }
  CHECK(tracker.distance() == doctest::Approx(36.5 * a));
}

TEST_CASE(
    "in_plane: a crack through a slab whose leading layer alternates is its in-plane length") {
  // A front through a slab 8 layers deep runs along x; at step k every layer is damaged to
  // x < k Dp and one face layer, z = 0 or the other face in turn, one Dp further (a front
  // that leads at one face, then the other). The origin is at mid-depth. In 3D the farthest
  // particle is then always on a face, and the tip hops across the depth every step; in the
  // plane its distance is the front's advance (docs/lua-api.md, sim:crack_tracker in_plane).
  const double a = 1e-3;
  const int layers = 8;
  const Lattice lattice = lpm::test::block_lattice(3, a, 40, 3, layers);
  const std::array<double, 3> o{0.0, 1.5 * a, 0.5 * layers * a};
  const Vec& X = lattice.reference_position();
  auto run = [&](bool in_plane) {
    CrackTrackerOptions opt;
    opt.path_spacing = 5 * a;
    opt.dt = 1.0;
    opt.speed_window = 1.0;
    opt.in_plane = in_plane;
    CrackTracker tracker("slab", o, all_particles(lattice), opt);
    Arr D = Arr::Zero(lattice.count());
    for (int k = 1; k <= 30; ++k) {
      const double lead_z = k % 2 ? 0.5 * a : (layers - 0.5) * a;
      for (Index p = 0; p < lattice.count(); ++p) {
        const double x = X[3 * p], y = X[3 * p + 1], z = X[3 * p + 2];
        if (std::abs(y - o[1]) > 0.6 * a) continue;
        if (x < k * a || (std::abs(z - lead_z) < 0.1 * a && x < (k + 1) * a)) D[p] = 1.0;
      }
      tracker.set_time(k);
      tracker.update(X, 3, D);
    }
    return std::pair{tracker.path_length(), tracker.length()};
  };
  // The front's farthest point in the plane: x = 30.5 Dp (the leading layer's last row).
  const double advance = 30.5 * a;
  const auto [plane_path, plane_eq12] = run(true);
  CHECK(plane_path == doctest::Approx(advance).epsilon(1e-12));
  CHECK(plane_eq12 == doctest::Approx(advance).epsilon(1e-12));
  // In 3D the depth hops count: each of the 30 moves crosses the 7 Dp between the face
  // layers, sqrt(1 + 7^2) = 7.07 Dp, so Eq. 12 is about 7 times the advance (208.9 Dp
  // measured), and the resampled path takes the depth into its partial segment (31.7 Dp).
  const auto [solid_path, solid_eq12] = run(false);
  MESSAGE("3D: path " << solid_path / a << " Dp, Eq. 12 " << solid_eq12 / a << " Dp; in the plane "
                      << plane_path / a << " Dp");
  CHECK(solid_eq12 > 6 * advance);
  CHECK(solid_path > advance + a);
}

TEST_CASE("causality bound: damage appearing far ahead is a jump, not growth") {
  // A row grows one particle per step (v = Dp/dt), then at step 20 a fully damaged particle
  // appears 16 Dp ahead of the tip. With max_speed = 2 Dp/dt the grown part is counted (a
  // move of Dp per step is within 2 Dp + path_spacing), the 16 Dp move is not: the
  // resampled path keeps its length, the fitted speed sees no spike, jumps() is 1, and the
  // growth after the jump counts again from the new tip. Eq. 12 (length()) is the paper's
  // measure and still adds the jump. Unbounded (the default), the jump is in the path.
  const double a = 1e-3, dt = 1.0;
  const Lattice lattice = lpm::test::block_lattice(2, a, 60, 3);
  const std::array<double, 3> o{-0.5 * a, 1.5 * a, 0.0};
  const Vec& X = lattice.reference_position();
  const auto on_row = [&](Index p) { return std::abs(X[2 * p + 1] - o[1]) < 0.1 * a; };
  for (bool bounded : {true, false}) {
    CAPTURE(bounded);
    CrackTrackerOptions opt;
    opt.path_spacing = 2 * a;
    opt.dt = dt;
    opt.speed_window = 6 * dt;
    if (bounded) opt.max_speed = 2 * a / dt;
    CrackTracker tracker("row", o, all_particles(lattice), opt);
    Arr D = Arr::Zero(lattice.count());
    double before = 0, max_speed_before = 0;
    for (int k = 1; k <= 30; ++k) {
      for (Index p = 0; p < lattice.count(); ++p) {
        const double x = X[2 * p];
        if (!on_row(p)) continue;
        if (x < (std::min(k, 19) + 0.1) * a) D[p] = 1.0;             // the growing crack
        if (k >= 20 && x > 34.4 * a && x < (34.6 + (k - 20)) * a) D[p] = 1.0;  // ahead, then grows
      }
      tracker.set_time(k * dt);
      tracker.update(X, 2, D);
      if (k == 19) {
        before = tracker.path_length();
        max_speed_before = tracker.max_speed();
      }
      if (k == 20) {
        if (bounded) {
          CHECK(tracker.jumps() == 1);
          CHECK(tracker.path_length() == before);
        } else {
          CHECK(tracker.jumps() == 0);
          CHECK(tracker.path_length() == doctest::Approx(before + 16 * a));
        }
      }
    }
    CHECK(tracker.length() == doctest::Approx(tracker.distance()).epsilon(1e-12));  // Eq. 12: a row
    if (bounded) {
      // After the jump the new crack grew 10 Dp more: counted.
      CHECK(tracker.path_length() == doctest::Approx(before + 10 * a));
      CHECK(tracker.max_speed() <= max_speed_before * 1.001 + 1e-12);
    } else {
      CHECK(tracker.max_speed() > 2 * max_speed_before);
    }
  }
}

TEST_CASE("fitted speed: 0 before initiation, the band's speed after, no Eq. 11 quantisation") {
  // A row that fails one particle every 4 steps: v = Dp / (4 dt). Its length is a staircase
  // within ±Dp/2 of a line of slope v, so the fit over a window of n steps is within
  // slope_error_bound(Dp/2) of v; one-step differences (Eq. 11) are 0 or Dp/dt = 4 v.
  const double a = 1e-3, dt = 1e-7, v = a / (4 * dt);
  const int n_window = 41;  // steps in the window: 40 dt
  const Lattice lattice = lpm::test::block_lattice(2, a, 80, 3);
  const std::array<double, 3> o{-0.5 * a, 1.5 * a, 0.0};  // Dp before the first particle
  CrackTrackerOptions opt;
  opt.path_spacing = 5 * a;
  opt.dt = dt;
  opt.speed_window = (n_window - 1) * dt;
  CrackTracker tracker("row", o, all_particles(lattice), opt);
  Arr D = Arr::Zero(lattice.count());
  const Vec& X = lattice.reference_position();
  const double bound = slope_error_bound(0.5 * a, 0.0, dt, n_window);
  MESSAGE("v = " << v << " m/s, fit error bound " << bound << " m/s");
  REQUIRE(bound < 0.2 * v);  // the window is long enough to say something
  int k_init = -1;
  double eq11_max = 0, fit_max = 0;
  bool within = true;
  for (int k = 1; k <= 280; ++k) {
    const int failed = k < 20 ? 0 : (k - 20) / 4 + 1;  // nothing for 19 steps
    for (Index p = 0; p < lattice.count(); ++p)
      if (std::abs(X[2 * p + 1] - o[1]) < 0.1 * a && X[2 * p] < failed * a) D[p] = 1.0;
    tracker.set_time(k * dt);
    tracker.update(X, 2, D);
    const double eq11 = tracker.sample_speed(k * dt);  // over this one step
    eq11_max = std::max(eq11_max, eq11);
    CHECK((eq11 == 0.0 || eq11 > 0.9 * a / dt));  // 0 or >= Dp/dt
    if (!tracker.initiated()) {
      CHECK(tracker.speed() == 0.0);  // no crack, no speed
      continue;
    }
    if (k_init < 0) k_init = k;
    if (k - k_init < n_window - 1) {
      CHECK(tracker.speed() == 0.0);  // the crack is younger than the window
      continue;
    }
    fit_max = std::max(fit_max, tracker.speed());
    within = within && std::abs(tracker.speed() - v) <= bound * (1 + 1e-9);
  }
  CHECK(k_init == 20);
  CHECK(within);
  CHECK(tracker.max_speed() == fit_max);
  CHECK(eq11_max == doctest::Approx(a / dt));  // Eq. 11 over a step: 4 v
  MESSAGE("Eq. 11 max " << eq11_max << " m/s, fitted max " << fit_max << " m/s");
}

TEST_CASE("fitted speed of a band 2-3 particles wide at 30 degrees") {
  // The band of the path test without the random delays: the tip still hops across it. The
  // path follows true + e with -h <= e <= N per_vertex + w (see the path test). Over a
  // window the growth of N per_vertex is a slope bias of at most v per_vertex / (s - h) (at
  // most one vertex per s - h of advance); the rest of e, within h + w + per_vertex (tip
  // behind the front, partial segment, the latest vertex), plus the front's lattice
  // staircase (<= Dp), is bounded by slope_error_bound. The window holds 40 Dp of growth.
  const double a = 1e-3, h = 1.0 * a, w = 2 * h, s = 5 * a, dt = 1e-7, vdt = 0.25 * a;
  const double v = vdt / dt, sp = s - h, per_vertex = std::sqrt(sp * sp + w * w) - sp;
  const int n_window = 161;
  const Lattice lattice = lpm::test::block_lattice(2, a, 90, 90);
  const std::array<double, 3> o{10 * a, 10 * a, 0};
  const auto along = band_coordinates(lattice, o, M_PI / 6, h);
  CrackTrackerOptions opt;
  opt.path_spacing = s;
  opt.dt = dt;
  opt.speed_window = (n_window - 1) * dt;
  CrackTracker tracker("band", o, all_particles(lattice), opt);
  Arr D = Arr::Zero(lattice.count());
  const double bound =
      v * per_vertex / sp + slope_error_bound(0.5 * (h + w + per_vertex + a), 0, dt, n_window);
  double worst = 0;
  for (int k = 1; k <= 320; ++k) {  // 80 Dp, inside the 90 x 90 lattice
    for (std::size_t p = 0; p < along.size(); ++p)
      if (along[p] >= 0 && along[p] <= k * vdt) D[static_cast<Index>(p)] = 1.0;
    tracker.set_time(k * dt);
    tracker.update(lattice.reference_position(), 2, D);
    if (tracker.speed() != 0.0) worst = std::max(worst, std::abs(tracker.speed() - v));
  }
  MESSAGE("v = " << v << " m/s: worst |fit - v| = " << worst << " m/s, bound " << bound
                 << " m/s; max fitted " << tracker.max_speed() << " m/s");
  CHECK(tracker.max_speed() > 0.0);
  CHECK(worst <= bound);
  CHECK(bound < 0.35 * v);  // a bound that means something: Eq. 11 over a step reads 4 v
}

TEST_CASE("crack tracker fed the changed particles alone follows the whole-region scan exactly") {
  // CrackTracker::update(..., changed, count, ...) looks only at the particles whose damage
  // changed: since damage never decreases, the others were seen when they crossed the
  // threshold. A lattice symmetric about the origin's row, so that equally far particles
  // (ties) keep appearing together; damage grows at random particles, some crossing 0.95.
  const int dim = 2, nx = 40, ny = 21;
  const Index N = nx * ny;
  Vec X(dim * N);
  for (Index p = 0; p < N; ++p) {
    X[dim * p] = static_cast<double>(p % nx);
    X[dim * p + 1] = static_cast<double>(p / nx) - 10.0;
  }
  std::vector<Index> region;
  for (Index p = 0; p < N; ++p)
    if (p % 7 != 3) region.push_back(p);  // ordered, with holes
  CrackTrackerOptions options;
  options.dt = 1.0;
  options.speed_window = 5.0;
  options.path_spacing = 1.5;
  options.max_speed = 4.0;  // some moves count as jumps
  CrackTracker whole("a", {0.0, 0.0, 0.0}, region, options), fed("a", {0.0, 0.0, 0.0}, region, options);
  auto rng = lpm::test::seeded_rng(7);
  std::uniform_int_distribution<Index> row(0, ny - 1);
  std::uniform_real_distribution<double> grow(0.0, 0.6);
  Arr D = Arr::Zero(N);
  std::vector<Index> changed;
  int moves = 0;
  for (int step = 1; step <= 300; ++step) {
    changed.clear();
    for (int k = 0; k < 6; ++k) {
      // The damaged zone widens with time, so that the tip keeps moving outwards.
      const Index reach = std::min<Index>(nx - 1, step / 6);
      const Index p = row(rng) * nx + std::uniform_int_distribution<Index>(0, reach)(rng);
      const Index mirror = (ny - 1 - p / nx) * nx + p % nx;  // its tie across y = 0
      for (Index q : {p, mirror}) {
        D[q] = std::min(1.0, D[q] + grow(rng));
        changed.push_back(q);
      }
    }
    std::sort(changed.begin(), changed.end());  // as the damage phase lists them
    changed.erase(std::unique(changed.begin(), changed.end()), changed.end());
    const auto before = whole.tip();
    whole.set_time(step);
    fed.set_time(step);
    whole.update(X, dim, D);
    fed.update(X, dim, D, changed.data(), static_cast<Index>(changed.size()), nullptr);
    moves += whole.tip() != before;
    CAPTURE(step);
    REQUIRE(fed.tip() == whole.tip());
    REQUIRE(fed.length() == whole.length());
    REQUIRE(fed.path_length() == whole.path_length());
    REQUIRE(fed.jumps() == whole.jumps());
    REQUIRE(fed.speed() == whole.speed());
    if (step == 150) {  // damage set by other means: the fed tracker must look at everything
      for (Index p = 0; p < nx; ++p) D[(ny - 1) * nx + p] = 1.0;  // a far row, in no list
      fed.rescan();
    }
  }
  CHECK(moves > 10);  // the tip moved, so the comparison means something
  CHECK(whole.jumps() > 0);
}

TEST_CASE("crack tracker options are checked") {
  const std::vector<Index> region = {0};
  CrackTrackerOptions opt;
  opt.dt = 1e-7;
  CHECK_NOTHROW(CrackTracker("ok", {0, 0, 0}, region, opt));
  auto bad = [&](auto change, const char* text) {
    CrackTrackerOptions o = opt;
    change(o);
    CHECK_THROWS_WITH_AS(CrackTracker("x", {0, 0, 0}, region, o), doctest::Contains(text),
                         lpm::Error);
  };
  bad([](CrackTrackerOptions& o) { o.dt = 0; }, "time step must be > 0");
  bad([](CrackTrackerOptions& o) { o.path_spacing = -1e-3; }, "path_spacing must be >= 0");
  bad([](CrackTrackerOptions& o) { o.speed_window = 0.5e-7; }, "at least one time step");
  bad([](CrackTrackerOptions& o) { o.speed_window = 1.0; }, "at most");
  bad([](CrackTrackerOptions& o) { o.threshold = 0; }, "threshold");
}

TEST_CASE("crack tracking inside a simulation follows a frozen damage field") {
  const double a = 1e-3;
  Body body = block_body(Model::PlaneStress, lpm::test::concrete(), a, 12, 5);
  const SetId all = body.lattice().add_set([](const double*) { return true; });
  const Lattice lattice = body.lattice();
  Simulation sim(std::move(body), elastic_options());
  const int id = sim.add_crack_tracker("crack", {0.0, 2.5 * a, 0.0}, all);
  CHECK(sim.crack_tracker_count() == 1);
  Arr D = Arr::Zero(sim.particles());
  for (Index i = 0; i < sim.particles(); ++i) {
    const double x = lattice.reference_position()[2 * i], y = lattice.reference_position()[2 * i + 1];
    if (std::abs(y - 2.5 * a) < 0.1 * a && x < 7 * a) D[i] = 0.96;
  }
  sim.set_damage(D);
  sim.step(3);
  const CrackTracker& t = sim.crack_tracker(id);
  CHECK(t.initiated());
  CHECK(t.tip()[0] == doctest::Approx(6.5 * a));
  CHECK(t.tip()[1] == doctest::Approx(2.5 * a));
  CHECK(t.length() == doctest::Approx(6.5 * a));
  CHECK(t.path_length() == doctest::Approx(6.5 * a));  // one move, 6.5 Dp >= s = 5 Dp
  CHECK(t.path_spacing() == doctest::Approx(kDefaultPathSpacing * a));
  // 2 µs, or 10 steps when that is longer (dt = 0.22 µs here).
  CHECK(t.speed_window() == std::max(kDefaultSpeedWindow, kMinDefaultWindowSteps * sim.dt()));
  CHECK(t.initiation_time() == doctest::Approx(sim.dt()));  // seen at the end of step 1
  // With a time step longer than 2 µs / 10 the default window spans 10 steps instead (the
  // simulation is only built, never stepped: dt needs no stability here).
  SimulationOptions coarse = elastic_options();
  coarse.dt = 1e-6;
  coarse.allow_unstable_dt = true;
  Simulation sim2(lpm::test::block_body(Model::PlaneStress, lpm::test::concrete(), a, 4, 4),
                  coarse);
  const SetId every = sim2.add_set([](const double*) { return true; });
  const int id2 = sim2.add_crack_tracker("coarse", {0, 0, 0}, every);
  CHECK(sim2.crack_tracker(id2).speed_window() == doctest::Approx(10 * coarse.dt.value()));
}

}  // TEST_SUITE
