// Distributed runs (engine/distributed/, docs/ARCHITECTURE.md "Distributed runs"): run on 1,
// 2 and 4 processes by ctest (label mpi). Every process also runs the serial simulation of
// the whole body and compares its fields with the gathered distributed ones.
//
// The fields must be equal bit for bit: the parts keep each row's serial order of entries,
// so the step's products are the serial ones, and the default dt of these scenes is Eq. 15's
// (the Lanczos limit, summed in another order, is not reached). What differs is only the
// order of the sums over processes (energies, momentum, reactions): those are compared to
// 1e-12 of their scale. A wrong ghost, a missed exchange or a bond counted twice shows at
// 1e-3 or more within a few steps.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>
#include <petscsys.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>

#include "../support.hpp"
#include "engine/distributed/ksp_static.hpp"
#include "engine/distributed/partition.hpp"
#include "engine/distributed/petsc_halo.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/io/checkpoint.hpp"

using namespace lpm;

namespace {

int world_rank() {
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int s = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &s);
  return s;
}

// max |a - b| / max |a| over the whole body's field.
double relative_difference(const std::vector<double>& a, const Eigen::Ref<const lpm::Vec>& b) {
  REQUIRE(static_cast<Index>(a.size()) == b.size());
  double diff = 0, scale = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff = std::max(diff, std::abs(a[i] - b[i]));
    scale = std::max(scale, std::abs(b[i]));
  }
  return scale > 0 ? diff / scale : diff;
}

// The whole lattice, or this process's band of its layers (Lattice::band), as lpm run
// builds it under mpirun (scripting/distributed.cpp, make_lattice).
Lattice lattice(int dim, double dp, const std::vector<double>& box, bool band, int slowest = -1) {
  if (!band) return Lattice(dim, dp, box, slowest);
  const auto [first, last] =
      band_layers(Lattice::layers(dim, dp, box, slowest), world_rank(), world_size());
  return Lattice::band(dim, dp, box, first, last, slowest);
}

// Kalthoff-Winkler as cases/kalthoff_winkler.lua builds it (docs/benchmarks.md §1): a steel
// plate with two remove-particle notches, a velocity ramp on the impacted edge between them.
Body kalthoff_winkler(double dp, bool band = false) {
  Material steel;
  steel.E = 190e9, steel.nu = 0.3, steel.rho = 8000;
  steel.strength = 1.9e9, steel.fracture_energy = 22130;
  Body body(lattice(2, dp, {0, 0, 0.100, 0.200}, band), steel, Model::PlaneStress, 0.009);
  body.lattice().remove_particles([&](const double* x) {
    return x[0] < 0.050 && ((x[1] < 0.075 && x[1] > 0.075 - dp) || (x[1] > 0.125 && x[1] < 0.125 + dp));
  });
  const SetId impact = body.lattice().add_set([&](const double* x) { return x[0] < dp && x[1] > 0.075 && x[1] < 0.125; });
  body.velocity_bc(impact, 0, ramp(16.5, 1e-6));
  return body;
}

// Dynamic crack branching with tractions of 1 MPa on the top and bottom rows.
Body crack_branching(double dp, bool band = false, int slowest = -1) {
  return lpm::test::crack_branching_plate(lattice(2, dp, {0, 0, 0.100, 0.040}, band, slowest), 1e6);
}

struct Trackers {
  int upper, lower;
};
Trackers add_trackers(Simulation& sim, std::array<double, 3> up, std::array<double, 3> low,
                      double above, double below, double dp) {
  const SetId ru = sim.add_set([=](const double* x) { return x[1] > above && x[0] > up[0] - 5 * dp; });
  const SetId rl = sim.add_set([=](const double* x) { return x[1] < below && x[0] > low[0] - 5 * dp; });
  return {sim.add_crack_tracker("upper", up, ru), sim.add_crack_tracker("lower", low, rl)};
}

// The largest |a - b| over the whole body's field: the step's products are the serial ones
// bit for bit, so the fields must be equal, not close.
double max_difference(const std::vector<double>& a, const Eigen::Ref<const lpm::Vec>& b) {
  REQUIRE(static_cast<Index>(a.size()) == b.size());
  double diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = std::abs(a[i] - b[i]);
    if (std::isnan(d)) return std::numeric_limits<double>::infinity();  // max() would drop it
    diff = std::max(diff, d);
  }
  return diff;
}

// Runs `steps` of the whole body here and of this process's part (of the whole body, or of
// `band`, this process's band of it), and compares.
void compare_with_serial(const Body& whole, Index steps, std::array<double, 3> up,
                         std::array<double, 3> low, double above, double below,
                         SimulationOptions options = {}, const Body* band = nullptr) {
  options.damage = true;
  const double dp = whole.spacing();
  Simulation serial(Body(whole), options);
  const Trackers ts = add_trackers(serial, up, low, above, below, dp);
  auto part = distribute(band ? *band : whole, PETSC_COMM_WORLD);
  const PetscHalo& halo = *part.halo;
  Simulation dist(std::move(part.body), options, part.halo);
  const Trackers td = add_trackers(dist, up, low, above, below, dp);
  REQUIRE(dist.dt() == serial.dt());
  REQUIRE(dist.phase_names() == serial.phase_names());
  serial.step(steps);
  dist.step(steps);

  const int dim = whole.dim();
  const Index b = halo.owned_begin(), n = halo.owned_end() - b;
  const auto gather = [&](const double* local, int width) { return halo.all_gather(local + b * width, width); };
  const Arr Dd = dist.damage();
  INFO("rank ", halo.rank(), " of ", halo.size());
  CHECK(serial.damage().maxCoeff() > 0.9);  // the comparison covers fracture
  CHECK(max_difference(gather(dist.displacement().data(), dim), serial.displacement()) == 0.0);
  CHECK(max_difference(gather(dist.velocity().data(), dim), serial.velocity()) == 0.0);
  CHECK(max_difference(gather(Dd.data(), 1), serial.damage().matrix()) == 0.0);
  CHECK(max_difference(gather(dist.stress_history().data(), 1), serial.stress_history().matrix()) == 0.0);
  const lpm::Vec sd = dist.stress(), ss = serial.stress();  // Voigt rows, particle-major
  const int nv = dim == 2 ? 3 : 6;
  CHECK(max_difference(gather(sd.data(), nv), ss) == 0.0);
  (void)n;

  const Energies es = serial.energy(), ed = dist.energy();
  CHECK(ed.kinetic == doctest::Approx(es.kinetic).epsilon(1e-12));
  CHECK(ed.strain == doctest::Approx(es.strain).epsilon(1e-12));
  CHECK(ed.external_work == doctest::Approx(es.external_work).epsilon(1e-12));
  // Momentum is a sum that nearly cancels (branching: opposite tractions), so its round-off
  // scale is the sum of the magnitudes, m sum |v|, not the result.
  const auto ms = serial.momentum(), md = dist.momentum();
  const double p_scale = whole.material().rho * whole.particle_volume() * serial.velocity().cwiseAbs().sum();
  for (int a = 0; a < dim; ++a) CHECK(std::abs(md[a] - ms[a]) <= 1e-12 * p_scale);
  for (int c = 0; c < static_cast<int>(whole.velocity_bcs().size()); ++c)
    CHECK(dist.constraint_force(c) == doctest::Approx(serial.constraint_force(c)).epsilon(1e-12));
  for (SetId s = 0; s < whole.lattice().set_count(); ++s)
    for (int a = 0; a < dim; ++a)
      CHECK(dist.reaction(s, a) == doctest::Approx(serial.reaction(s, a)).scale(1.0).epsilon(1e-12));
  for (auto [i, j] : {std::pair{ts.upper, td.upper}, std::pair{ts.lower, td.lower}}) {
    const CrackTracker& a = serial.crack_tracker(i);
    const CrackTracker& c = dist.crack_tracker(j);
    CHECK(a.initiated());
    CHECK(c.initiated() == a.initiated());
    CHECK(c.path_length() == doctest::Approx(a.path_length()).epsilon(1e-12));
    for (int k = 0; k < dim; ++k) CHECK(c.tip()[k] == a.tip()[k]);
  }
}

}  // namespace

TEST_CASE("slabs: contiguous, balanced ranges; every bond of an owned particle is in the part") {
  const Body whole = crack_branching(2e-3);
  const int ranks = 3;
  const auto bounds = slab_bounds(whole.lattice().count(), ranks);
  CHECK(bounds.front() == 0);
  CHECK(bounds.back() == whole.lattice().count());
  Index bonds = 0;
  for (int r = 0; r < ranks; ++r) {
    CHECK(bounds[r + 1] - bounds[r] >= whole.lattice().count() / ranks);
    const PartPlan plan = plan_part(whole.lattice(), r, ranks);
    const Lattice part = whole.lattice().part(plan.particles, plan.owned_begin, plan.owned_end);
    CHECK(part.owned_end() - part.owned_begin() == bounds[r + 1] - bounds[r]);
    // Owned particles keep all their bonds: the boundary-corrected volume of Eq. 18 and the
    // rows of C and B^T are whole.
    const auto whole_counts = whole.lattice().bond_counts(), counts = part.bond_counts();
    for (Index q = part.owned_begin(); q < part.owned_end(); ++q)
      CHECK(counts[q] == whole_counts[plan.particles[q]]);
    // Bonds are counted once over the parts by their first end.
    for (const auto& b : part.bonds()) bonds += (b.i >= part.owned_begin() && b.i < part.owned_end());
    // A set keeps its owned members only.
    for (SetId s = 0; s < whole.lattice().set_count(); ++s)
      for (Index q : part.set(s)) CHECK((q >= part.owned_begin() && q < part.owned_end()));
  }
  CHECK(bonds == static_cast<Index>(whole.lattice().bonds().size()));
}

TEST_CASE("bands: each process's band alone gives the part of the whole body with the same slabs") {
  // lpm run under mpirun builds no whole body (scripting/distributed.cpp): each process
  // builds its band of layers (Lattice::band) with the script's edits, and distribute()
  // plans its part from the bands' counts. That part must be the whole body's part for the
  // same slab boundaries: the same particles in the same order, bonds and sets.
  for (bool branching : {false, true}) {
    CAPTURE(branching);
    const Body whole = branching ? crack_branching(1e-3) : kalthoff_winkler(1e-3);
    const Body band = branching ? crack_branching(1e-3, true) : kalthoff_winkler(1e-3, true);
    auto part = distribute(band, PETSC_COMM_WORLD);
    const PetscHalo& halo = *part.halo;
    std::vector<Index> bounds(world_size() + 1, 0);
    const std::vector<double> counts = [&] {
      const double n = static_cast<double>(halo.owned_end() - halo.owned_begin());
      return halo.gather_per_process(&n, 1);
    }();
    for (int r = 0; r < world_size(); ++r)
      bounds[r + 1] = bounds[r] + static_cast<Index>(counts[r]);
    REQUIRE(bounds.back() == whole.lattice().count());
    const PartPlan plan = plan_part(whole.lattice(), world_rank(), bounds);
    const Body expected = part_of(whole, plan);
    const Lattice& a = part.body.lattice();
    const Lattice& b = expected.lattice();
    REQUIRE(a.count() == b.count());
    CHECK(a.owned_begin() == b.owned_begin());
    CHECK(a.owned_end() == b.owned_end());
    CHECK(a.reference_position() == b.reference_position());
    for (Index q = 0; q < a.count(); ++q) CHECK(halo.global_index(q) == plan.particles[q]);
    REQUIRE(a.bonds().size() == b.bonds().size());
    for (std::size_t k = 0; k < a.bonds().size(); ++k) {
      CHECK(a.bonds()[k].i == b.bonds()[k].i);
      CHECK(a.bonds()[k].j == b.bonds()[k].j);
      CHECK(a.bonds()[k].direction == b.bonds()[k].direction);
    }
    REQUIRE(a.set_count() == b.set_count());
    for (SetId s = 0; s < a.set_count(); ++s) CHECK(a.set(s) == b.set(s));
    CHECK(part.body.velocity_bcs().size() == expected.velocity_bcs().size());
    CHECK(part.body.traction_bcs().size() == expected.traction_bcs().size());
  }
  // Bands that removed different particles from the layers they share: every process stops.
  if (world_size() > 1) {
    Body odd = kalthoff_winkler(1e-3, true);
    const double edge = 0.040 + 0.010 * world_rank();  // a "random" predicate
    odd.lattice().remove_particles([&](const double* x) { return x[0] > edge; });
    CHECK_THROWS_WITH_AS(distribute(odd, PETSC_COMM_WORLD),
                         doctest::Contains("processes built different bodies"), Error);
  }
}

TEST_CASE("halo: the ghosts receive their owners' values, for fields of 1 and 2 values per particle") {
  const Body whole = kalthoff_winkler(4e-3);
  auto part = distribute(whole, PETSC_COMM_WORLD);
  const PetscHalo& halo = *part.halo;
  for (int width : {1, 2}) {
    std::vector<double> f(halo.local_count() * width, -1.0);
    for (Index q = halo.owned_begin(); q < halo.owned_end(); ++q)
      for (int a = 0; a < width; ++a) f[q * width + a] = 10.0 * halo.global_index(q) + a;
    halo.update_ghosts(f.data(), width);
    for (Index q = 0; q < halo.local_count(); ++q)
      for (int a = 0; a < width; ++a) CHECK(f[q * width + a] == 10.0 * halo.global_index(q) + a);
    // Gathered in the body's order: on every process, or on rank 0 alone (a checkpoint).
    const std::vector<double> all = halo.all_gather(f.data() + halo.owned_begin() * width, width);
    const std::vector<double> root =
        halo.gather_on_root(f.data() + halo.owned_begin() * width, width);
    REQUIRE(static_cast<Index>(all.size()) == whole.lattice().count() * width);
    for (Index g = 0; g < whole.lattice().count(); ++g)
      for (int a = 0; a < width; ++a) CHECK(all[g * width + a] == 10.0 * g + a);
    CHECK(root == (world_rank() == 0 ? all : std::vector<double>{}));
  }
  CHECK(halo.sum(1.0) == world_size());
  CHECK(halo.max(static_cast<double>(world_rank())) == world_size() - 1);
  // The farthest candidate wins; among equal keys the lowest global index.
  double key = 1.0, payload[2] = {double(world_rank()), 0.0};
  Index global = halo.global_index(halo.owned_begin());
  halo.max_location(key, global, payload, 2);
  CHECK(global == 0);
  CHECK(payload[0] == 0.0);
  key = world_rank() == world_size() - 1 ? 2.0 : 1.0;
  global = world_rank() == 0 ? -1 : halo.global_index(halo.owned_begin());
  payload[0] = world_rank();
  halo.max_location(key, global, payload, 1);
  // (One process: rank 0 offers nothing, so key and payload stay as they were.)
  CHECK(key == 2.0);
  CHECK(payload[0] == world_size() - 1);
  global = -1;
  key = 5.0;
  halo.max_location(key, global, payload, 1);
  CHECK(global == -1);
  CHECK(key == 5.0);
}

TEST_CASE("overlapped exchanges: the bonds between owned particles go first, with the plain bits") {
  // InternalForce::compute_overlapped runs B u and the bond forces on the bonds between owned
  // particles while u's and S's ghosts travel (Halo::begin_update / end_update). Ghost
  // displacements start as NaN: read before their exchange ends they spread NaN (on the
  // process that begins first at least: MPI may fill a later one's ghosts already inside
  // begin); S's ghosts hold partial sums of C dl until their exchange ends, which change the
  // forces of the bonds that reach them. A slab of
  // KW at 1 mm is >= 50 particle rows deep on 4 processes, and only the bonds of the lower
  // ghosts and of the last owned row wait for the exchange: >= 90% of the part's bonds.
  const Body whole = kalthoff_winkler(1e-3);
  auto part = distribute(whole, PETSC_COMM_WORLD);
  const PetscHalo& halo = *part.halo;
  const Operators ops = assemble_operators(part.body, /*with_B_csr=*/false);
  InternalForce plain(ops), over(ops);
  plain.set_halo(&halo);
  over.set_halo(&halo);
  REQUIRE(over.overlaps());
  MESSAGE("rank ", halo.rank(), ": ", over.interior_bonds(), " of ", ops.bonds, " bonds overlap the exchanges");
  CHECK(over.interior_bonds() >= 0.9 * ops.bonds);
  // Whole-body fields by global index: u random-looking, D > 0 on a band across the slabs.
  const Index N = halo.local_count(), b = halo.owned_begin(), e = halo.owned_end();
  lpm::Vec u(2 * N), u_over(2 * N);
  Arr D = Arr::Zero(N);
  const lpm::Vec& X = part.body.lattice().reference_position();
  for (Index q = 0; q < N; ++q) {
    const double g = static_cast<double>(halo.global_index(q));
    u[2 * q] = 1e-6 * std::sin(0.37 * g);
    u[2 * q + 1] = 1e-6 * std::cos(0.91 * g);
    if (X[2 * q] > 0.040 && X[2 * q] < 0.060) D[q] = 0.5 + 0.4 * std::sin(g);
  }
  u_over = u;
  for (Index q = 0; q < N; ++q)
    if (q < b || q >= e) u_over[2 * q] = u_over[2 * q + 1] = std::nan("");
  for (bool damaged : {false, true}) {
    CAPTURE(damaged);
    if (damaged) {
      plain.set_damage(D);
      over.set_damage(D);
    }
    lpm::Vec F(2 * N), F_over(2 * N), f0(ops.bonds), f0_over(ops.bonds);
    lpm::Vec v = u, v_over = u_over;
    halo.update_ghosts(v.data(), 2);
    plain.compute(v, F);
    halo.begin_update(v_over.data(), 2);
    over.compute_overlapped(v_over, F_over);
    CHECK(max_difference(std::vector<double>(F_over.data() + 2 * b, F_over.data() + 2 * e), F.segment(2 * b, 2 * (e - b))) == 0.0);
    CHECK(F_over.segment(2 * b, 2 * (e - b)).allFinite());
    plain.undamaged_bond_forces(v, f0);
    v_over = u_over;
    halo.begin_update(v_over.data(), 2);
    over.undamaged_bond_forces_overlapped(v_over, f0_over);
    CHECK(max_difference(std::vector<double>(f0_over.data(), f0_over.data() + ops.bonds), f0) == 0.0);
  }
}

TEST_CASE("Kalthoff-Winkler at 1 mm: 1000 steps distributed give the serial fields bit for bit") {
  // Slabs along y: the impacted edge (75 < y < 125 mm) straddles y = 100 mm, the boundary of
  // 2 processes, and the cracks cross y = 150 mm, a boundary of 4; 1000 steps are 157 µs.
  // Each process builds its band alone, as lpm run does (the tension-only and midpoint
  // cases below split the whole body).
  const Body band = kalthoff_winkler(1e-3, true);
  compare_with_serial(kalthoff_winkler(1e-3), 1000, {0.050, 0.125, 0}, {0.050, 0.075, 0},
                      0.125 - 2e-3, 0.075 + 2e-3, {}, &band);
}

TEST_CASE("Kalthoff-Winkler at 1 mm, tension-only damage: the serial fields bit for bit") {
  // Tension-only damage takes another kernel once the body is damaged anywhere: every part
  // must switch with it (Simulation::agree_on_damaged). (Midpoint damage, below, updates D
  // inside the force phase, between the two uses of S.)
  SimulationOptions tension;
  tension.tension_only_damage = true;
  compare_with_serial(kalthoff_winkler(1e-3), 1000, {0.050, 0.125, 0}, {0.050, 0.075, 0}, 0.125 - 2e-3,
                      0.075 + 2e-3, tension);
}

TEST_CASE("Kalthoff-Winkler at 1 mm, damage at the midpoint: the serial fields bit for bit") {
  SimulationOptions midpoint;
  midpoint.damage_at = SimulationOptions::DamageAt::Midpoint;
  compare_with_serial(kalthoff_winkler(1e-3), 1000, {0.050, 0.125, 0}, {0.050, 0.075, 0}, 0.125 - 2e-3,
                      0.075 + 2e-3, midpoint);
}

TEST_CASE("Kalthoff-Winkler at 1 mm, exchanges not overlapped: the serial fields bit for bit") {
  // Without the overlap every phase reads S's ghosts after a plain exchange (the damage
  // phase's f0 and its one-pass stress and history, raise_history_from_f0, included).
  SimulationOptions plain;
  plain.overlap_exchanges = false;
  compare_with_serial(kalthoff_winkler(1e-3), 1000, {0.050, 0.125, 0}, {0.050, 0.075, 0},
                      0.125 - 2e-3, 0.075 + 2e-3, plain);
}

TEST_CASE("crack branching at 1 mm: 1000 steps distributed give the serial fields bit for bit") {
  // The precrack lies on y = 20 mm, the boundary of 2 processes: its cut bonds and the
  // crack's damaged bonds straddle it; the tractions act on the first and last process.
  // Each process cuts the precrack in its own band.
  const Body band = crack_branching(1e-3, true);
  compare_with_serial(crack_branching(1e-3), 1000, {0.050, 0.020, 0}, {0.050, 0.020, 0},
                      0.020 - 2e-3, 0.020 + 2e-3, {}, &band);
}

TEST_CASE("crack branching at 1 mm, a random strength field: the serial fields bit for bit") {
  // Each process makes the whole box's field and reads its particles' cells
  // (engine/model/random_field.hpp), and the H_S table spans every cell's l_ch: the same
  // strength and H_S per particle on any number of processes, so the same run.
  Material m = lpm::test::concrete(true);
  RandomField f;
  f.mean = *m.strength;
  f.cov = 0.1;
  f.marginal = RandomField::Marginal::Lognormal;
  f.correlation_length = 2e-3;
  f.seed = 5;
  m.strength_field = f;
  auto plate = [&](bool band) {
    return lpm::test::crack_branching_plate(lattice(2, 1e-3, {0, 0, 0.100, 0.040}, band), 1e6, m);
  };
  const Body band = plate(true);
  compare_with_serial(plate(false), 1000, {0.050, 0.020, 0}, {0.050, 0.020, 0}, 0.020 - 2e-3,
                      0.020 + 2e-3, {}, &band);
}

TEST_CASE("a checkpoint the processes write together is the serial one, and restores bit for bit") {
  // Every process writes its own rows of the fields (CheckpointWriters), rank 0 the rest: the
  // file must hold the serial run's fields exactly (the runs are equal bit for bit, above),
  // in the serial layout, and the run restored from it must go on as the uninterrupted one.
  // Branching at 1 mm: damage and both trackers are in the state after 400 steps.
  const int rank = world_rank(), size = world_size();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("lpm_test_ckpt_" + std::to_string(size));
  if (rank == 0) std::filesystem::create_directories(dir);
  MPI_Barrier(PETSC_COMM_WORLD);
  const std::string serial_path = (dir / "serial.h5").string(), path = (dir / "dist.h5").string();
  SimulationOptions options;
  options.damage = true;
  const Body whole = crack_branching(1e-3), band = crack_branching(1e-3, true);
  const double dp = 1e-3;
  const auto trackers = [&](Simulation& sim) {
    add_trackers(sim, {0.050, 0.020, 0}, {0.050, 0.020, 0}, 0.020 - 2e-3, 0.020 + 2e-3, dp);
  };
  Simulation serial(Body(whole), options);
  trackers(serial);
  auto part = distribute(band, PETSC_COMM_WORLD);
  const PetscHalo& halo = *part.halo;
  Simulation dist(Body(part.body), options, part.halo);
  trackers(dist);
  serial.step(400);
  dist.step(400);
  REQUIRE(serial.damage().maxCoeff() > 0.5);  // the state holds damage
  if (rank == 0) write_checkpoint(serial_path, make_checkpoint(serial));
  const MPI_Comm comm = PETSC_COMM_WORLD;
  write_checkpoint(path, make_checkpoint(dist), CheckpointWriters{&comm, rank == 0});
  MPI_Barrier(PETSC_COMM_WORLD);  // the serial file is complete
  const Checkpoint a = read_checkpoint(serial_path), b = read_checkpoint(path);
  CHECK(b.state.D.size() == whole.lattice().count());  // the whole body, read whole
  CHECK(b.state.u == a.state.u);
  CHECK(b.state.v == a.state.v);
  CHECK((b.state.D == a.state.D).all());
  CHECK((b.state.sigma_t == a.state.sigma_t).all());
  CHECK(b.state.step == a.state.step);
  // Sums over processes (constraint forces, external work) in another order: 1e-12.
  CHECK(b.state.external_work == doctest::Approx(a.state.external_work).epsilon(1e-12));
  REQUIRE(b.state.boundary.size() == a.state.boundary.size());
  for (std::size_t i = 0; i < a.state.boundary.size(); ++i)
    CHECK(b.state.boundary[i] == doctest::Approx(a.state.boundary[i]).epsilon(1e-12));
  REQUIRE(b.state.trackers.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    REQUIRE(b.state.trackers[k].size() == a.state.trackers[k].size());
    for (std::size_t i = 0; i < a.state.trackers[k].size(); ++i)
      CHECK(b.state.trackers[k][i] == doctest::Approx(a.state.trackers[k][i]).epsilon(1e-12));
  }
  // Restored on the parts from the rows each covers, 300 more steps: the uninterrupted run.
  auto again = distribute(band, PETSC_COMM_WORLD);
  Simulation restored(Body(again.body), options, again.halo);
  trackers(restored);
  const Index first = halo.global_index(0), last = halo.global_index(halo.local_count() - 1);
  const CheckpointRows rows{first, last + 1 - first};
  restore_checkpoint(restored, read_checkpoint(path, &rows), path);
  serial.step(300);
  restored.step(300);
  const Index o = halo.owned_begin();
  const auto gather = [&](const double* local, int width) {
    return halo.all_gather(local + o * width, width);
  };
  const Arr Dr = restored.damage();
  CHECK(max_difference(gather(restored.displacement().data(), 2), serial.displacement()) == 0.0);
  CHECK(max_difference(gather(Dr.data(), 1), serial.damage().matrix()) == 0.0);
  // A process whose rows do not fit the body: every process has the error, no file is left.
  Checkpoint bad = make_checkpoint(dist);
  if (rank == size - 1) bad.state.rows_begin += 1;
  const std::string bad_path = (dir / "bad.h5").string();
  if (size > 1) {
    CHECK_THROWS_WITH_AS(write_checkpoint(bad_path, bad, CheckpointWriters{&comm, rank == 0}),
                         doctest::Contains("are not rows of"), Error);
    MPI_Barrier(PETSC_COMM_WORLD);
    CHECK_FALSE(std::filesystem::exists(bad_path));
    int leftovers = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      leftovers += e.path().filename().string().find(".tmp") != std::string::npos;
    CHECK(leftovers == 0);
    // A directory that rank 0 sees and the others do not (here: each process in a working
    // directory of its own, and a relative path): every process has the error before the
    // collective open, and rank 0 leaves no file.
    const std::filesystem::path mine = dir / ("cwd" + std::to_string(rank));
    std::filesystem::create_directories(mine);
    const std::filesystem::path back = std::filesystem::current_path();
    std::filesystem::current_path(mine);
    const Checkpoint here = make_checkpoint(dist);
    CHECK_THROWS_WITH_AS(write_checkpoint("c.h5", here, CheckpointWriters{&comm, rank == 0}),
                         doctest::Contains("every process must see the checkpoint's directory"),
                         Error);
    std::filesystem::current_path(back);
    CHECK(std::filesystem::is_empty(mine));
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  if (rank == 0) std::filesystem::remove_all(dir);
}

TEST_CASE("crack branching at 1 mm, slabs across x (slowest_axis): the serial fields bit for bit") {
  // Numbered with x slowest, the 100 mm length is cut into slabs instead of the 40 mm
  // height: the precrack (x < 50 mm) and the crack cross the boundary of 2 processes at
  // x = 50 mm and those of 4; the tractions act on every process. The serial run has the
  // same numbering.
  const Body band = crack_branching(1e-3, true, 0);
  REQUIRE(band.lattice().slowest_axis() == 0);
  compare_with_serial(crack_branching(1e-3, false, 0), 1000, {0.050, 0.020, 0}, {0.050, 0.020, 0},
                      0.020 - 2e-3, 0.020 + 2e-3, {}, &band);
}

TEST_CASE("static solve with KSP on the parts gives CHOLMOD's solve of the whole body") {
  // A damaged concrete strip (non-local term on, nu = 0.2) fixed along x on its left edge and
  // at one corner along y, pulled by a traction on its right edge and pushed by a prescribed
  // displacement on its top right corner. Why 1e-10: both are direct factorisations of the
  // same K_ff (CHOLMOD's Cholesky serially, MUMPS's LU here), which agree to round-off times
  // the condition number, about (L/Dp)^2 = 1.6e3 here: ~1e-13; 1e-10 leaves room for the
  // pivoting, and a missing or doubled contribution of a bond or particle shows at 1e-3.
  Material concrete;
  concrete.E = 32e9, concrete.nu = 0.2, concrete.rho = 2450;
  concrete.strength = 4.5e6, concrete.fracture_energy = 3;
  Body whole(Lattice(2, 1e-3, {0, 0, 0.040, 0.020}), concrete, Model::PlaneStress, 1e-3);
  const SetId left = whole.lattice().add_set([](const double* x) { return x[0] < 1e-3; });
  const SetId corner = whole.lattice().add_set([](const double* x) { return x[0] < 1e-3 && x[1] < 1e-3; });
  const SetId right = whole.lattice().add_set([](const double* x) { return x[0] > 0.039; });
  const SetId top_right = whole.lattice().add_set([](const double* x) { return x[0] > 0.035 && x[1] > 0.019; });
  const auto problem_on = [&](const Lattice& lat) {
    StaticProblem p;
    p.displacements.push_back({lat.set(left), 0, 0.0, {}});
    p.displacements.push_back({lat.set(corner), 1, 0.0, {}});
    p.displacements.push_back({lat.set(top_right), 1, -2e-6, {}});
    p.tractions.push_back({lat.set(right), 0, 1e6});
    return p;
  };
  Arr D_whole = Arr::Zero(whole.lattice().count());
  const lpm::Vec& X = whole.lattice().reference_position();
  for (Index p = 0; p < D_whole.size(); ++p)  // a damaged band across the middle
    if (std::abs(X[2 * p] - 0.020) < 1.5e-3) D_whole[p] = 0.6;
  const Operators ops_whole = assemble_operators(whole, true);
  const StaticSolution serial = solve_static(whole, ops_whole, problem_on(whole.lattice()), D_whole);

  auto part = distribute(whole, PETSC_COMM_WORLD);
  const PetscHalo& halo = *part.halo;
  const Operators ops = assemble_operators(part.body, true);
  Arr D(halo.local_count());
  for (Index q = 0; q < D.size(); ++q) D[q] = D_whole[halo.global_index(q)];
  const PartStaticSolution dist = solve_static_part(part.body, ops, halo, problem_on(part.body.lattice()), D);
  INFO("rank ", halo.rank(), " of ", halo.size(), ", ", dist.method);
  CHECK(dist.constrained == static_cast<Index>(serial.constrained.size()));
  CHECK(dist.residual < 1e-12);
  const Index b = halo.owned_begin();
  const double rd = relative_difference(halo.all_gather(dist.displacement.data() + b * 2, 2), serial.displacement);
  if (halo.rank() == 0) MESSAGE(halo.size(), " processes, ", dist.method, ": |u - u_CHOLMOD| / |u| = ", rd);
  CHECK(rd <= 1e-10);
  // Ghosts hold their owners' values.
  for (Index q = 0; q < halo.local_count(); ++q)
    CHECK(std::abs(dist.displacement[2 * q] - serial.displacement[2 * halo.global_index(q)]) <=
          1e-10 * serial.displacement.cwiseAbs().maxCoeff());
  REQUIRE(dist.reaction_totals.size() == serial.reaction_totals.size());
  const double force_scale = 1e6 * whole.particle_area() * static_cast<double>(whole.lattice().set(right).size());
  for (std::size_t e = 0; e < serial.reaction_totals.size(); ++e)
    CHECK(std::abs(dist.reaction_totals[e] - serial.reaction_totals[e]) <= 1e-10 * force_scale);
}

int main(int argc, char** argv) {
  PetscInitialize(&argc, &argv, nullptr, nullptr);
  doctest::Context context(argc, argv);
  if (world_rank() != 0) context.setOption("minimal", true);  // failures only, from any rank
  int failed = context.run();
  // Every process's verdict: a failure on one rank fails the run on all.
  MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD);
  PetscFinalize();
  return failed ? 1 : 0;
}
