// Checkpoint and restart (engine/io/checkpoint.hpp): a run continued from a checkpoint equals
// the uninterrupted run bit for bit, a checkpoint refuses a simulation built differently,
// and a resumed output file keeps what the checkpoint recorded.
#include <doctest/doctest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "../../h5_reader.hpp"
#include "../support.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/io/checkpoint.hpp"
#include "engine/io/output_hdf5.hpp"

namespace fs = std::filesystem;
using namespace lpm;
using lpm::test::damaging_plate;

using lpm::test::TempDir;

namespace {

// The damaging plate with a crack tracker along the notch.
std::unique_ptr<Simulation> plate_simulation(double v_pull = 2.0, int n = 40,
                                             const SimulationOptions& options = {}) {
  auto sim = std::make_unique<Simulation>(damaging_plate(n, v_pull), options);
  const double a = 1e-3;
  const SetId region = sim->add_set([&](const double* x) { return x[0] > n * a / 3.0 - 2 * a; });
  sim->add_crack_tracker("notch", {n * a / 3.0, n * a / 2.0, 0.0}, region);
  return sim;
}

// The plate after `steps` steps, checkpointed to dir/c.h5: that file's path.
std::string plate_checkpoint(const TempDir& dir, int steps) {
  auto sim = plate_simulation();
  sim->step(steps);
  const std::string path = dir.file("c.h5");
  write_checkpoint(path, make_checkpoint(*sim));
  return path;
}

// Bitwise equality of the states (== on doubles: NaN never appears in these fields).
void check_same(Simulation& a, Simulation& b) {
  CHECK(a.step_count() == b.step_count());
  CHECK(a.time() == b.time());
  CHECK(a.displacement() == b.displacement());
  CHECK(a.velocity() == b.velocity());
  CHECK((a.damage() == b.damage()).all());
  CHECK((a.stress_history() == b.stress_history()).all());
  CHECK(a.crack_normal() == b.crack_normal());
  const Energies ea = a.energy(), eb = b.energy();
  CHECK(ea.kinetic == eb.kinetic);
  CHECK(ea.strain == eb.strain);
  CHECK(ea.external_work == eb.external_work);
  CHECK(a.constraint_force(0) == b.constraint_force(0));
  const CrackTracker &ta = a.crack_tracker(0), &tb = b.crack_tracker(0);
  CHECK(ta.length() == tb.length());
  CHECK(ta.path_length() == tb.path_length());
  CHECK(ta.speed() == tb.speed());
  CHECK(ta.max_speed() == tb.max_speed());
  CHECK(ta.tip() == tb.tip());
  CHECK(ta.jumps() == tb.jumps());
}

}  // namespace

TEST_SUITE("checkpoint") {

TEST_CASE("a run continued from a checkpoint equals the uninterrupted run bit for bit") {
  TempDir dir("ckpt_continue");
  // With "isotropic" too: its particles' H_S come from the crack normals the checkpoint holds.
  for (Regularization r : {Regularization::Energy, Regularization::Isotropic}) {
  CAPTURE(to_string(r));
  SimulationOptions o;
  o.regularization = r;
  // 60 steps: the crack starts near step 25 and runs; the checkpoint at 35 falls mid-growth,
  // with damage, history and tracker windows all in flight.
  auto whole = plate_simulation(2.0, 40, o);
  whole->step(60);
  REQUIRE(whole->damage().maxCoeff() > 0.95);
  REQUIRE(whole->crack_tracker(0).initiated());

  auto first = plate_simulation(2.0, 40, o);
  first->step(35);
  REQUIRE(first->damage().maxCoeff() > 0.0);
  const std::string path = dir.file("run.checkpoint.h5");
  write_checkpoint(path, make_checkpoint(*first));
  first->step(25);
  check_same(*first, *whole);  // writing a checkpoint does not disturb the run

  auto resumed = plate_simulation(2.0, 40, o);
  restore_checkpoint(*resumed, read_checkpoint(path), path);
  CHECK(resumed->step_count() == 35);
  resumed->step(25);
  check_same(*resumed, *whole);
  // Derived quantities follow from the state: the stress of Eq. 4 and the force.
  CHECK(resumed->stress() == whole->stress());
  CHECK(resumed->internal_force() == whole->internal_force());
  }
}

TEST_CASE("a checkpoint refuses a simulation built differently, naming what differs") {
  TempDir dir("ckpt_mismatch");
  const std::string path = plate_checkpoint(dir, 10);
  const Checkpoint c = read_checkpoint(path);
  const auto message = [&](Simulation& other, const Checkpoint* k = nullptr) {
    try {
      restore_checkpoint(other, k ? *k : c, path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto faster = plate_simulation(3.0);  // another loading
  CHECK(message(*faster).find("its boundary differs") != std::string::npos);
  CHECK(faster->step_count() == 0);  // unchanged
  auto larger = plate_simulation(2.0, 41);  // another lattice
  CHECK(message(*larger).find(
            "its lattice differs: 1600 particles in the checkpoint, 1681 particles in "
            "this simulation; its ") != std::string::npos);
  auto untracked = std::make_unique<Simulation>(damaging_plate(40, 2.0));
  CHECK(message(*untracked).find("its trackers differs") != std::string::npos);
  SimulationOptions paper;
  paper.regularization = Regularization::Paper;
  Simulation other_law(damaging_plate(40, 2.0), paper);
  const SetId region = other_law.add_set([](const double* x) { return x[0] > 40e-3 / 3.0 - 2e-3; });
  other_law.add_crack_tracker("notch", {40e-3 / 3.0, 20e-3, 0.0}, region);
  CHECK(message(other_law).find("its parameters differs") != std::string::npos);
  // What is per particle, bond or dof is hashed item by item (Simulation::fingerprint), so
  // that the fingerprint is the same for every split into processes: a difference in the
  // items alone, with every count and value the same, must still show.
  const double a = 1e-3, n = 40;
  const auto variant = [&](int which) {
    Body body = test::block_body(Model::PlaneStress, test::concrete(true), a, 40, 40);
    Lattice& l = body.lattice();
    // 1: the precrack two spacings longer (the same particles, fewer bonds).
    l.cut_bonds({-a, n * a / 2.0}, {n * a / 3.0 + (which == 1 ? 2 * a : 0.0), n * a / 2.0});
    const SetId top = l.add_set([&](const double* x) { return x[1] > (n - 1) * a; });
    const SetId bottom = l.add_set([&](const double* x) { return x[1] < a; });
    const SetId right = l.add_set([&](const double* x) { return x[0] > (n - 1) * a; });
    // 2: the top pulled along x (other dofs, the same values).
    body.velocity_bc(top, which == 2 ? 0 : 1, ramp(2.0, 5e-6));
    body.velocity_bc(bottom, 1, ramp(-2.0, 5e-6));
    body.traction_bc(right, 0,
                     TimeFunction([](double t) { return 1e6 * std::min(t / 5e-6, 1.0); }));
    // 3: a no-damage zone at the right edge.
    if (which == 3) body.no_damage(right);
    auto sim = std::make_unique<Simulation>(std::move(body));
    // 4: the tracker's region one spacing wider.
    const double from = n * a / 3.0 - (which == 4 ? 3 : 2) * a;
    const SetId region = sim->add_set([&](const double* x) { return x[0] > from; });
    sim->add_crack_tracker("notch", {n * a / 3.0, n * a / 2.0, 0.0}, region);
    return sim;
  };
  CHECK(message(*variant(0)) == "no error");  // the variants are the plate but for one thing
  CHECK(message(*variant(1)).find("its operators differs") != std::string::npos);
  CHECK(message(*variant(2)).find("its boundary differs") != std::string::npos);
  CHECK(message(*variant(3)).find("its parameters differs") != std::string::npos);
  CHECK(message(*variant(4)).find("its trackers differs") != std::string::npos);
  // dt to 1e-12: the last bits of a dt at the spectral limit round with the split into
  // processes (its Lanczos sums); a dt 1e-9 away was built otherwise.
  Checkpoint near = c, far = c;
  near.dt = std::nextafter(c.dt, 1.0);
  far.dt = c.dt * (1 + 1e-9);
  CHECK(message(*plate_simulation(), &near) == "no error");
  CHECK(message(*plate_simulation(), &far).find("was written with dt = ") != std::string::npos);
}

TEST_CASE("a checkpoint of another material names the values that differ") {
  const auto contains = [](const std::string& text, const std::string& part) {
    const bool found = text.find(part) != std::string::npos;
    if (!found) MESSAGE(text);
    return found;
  };
  TempDir dir("ckpt_material");
  const auto simulation = [](const Material& m) {
    return std::make_unique<Simulation>(test::block_body(Model::PlaneStress, m, 1e-3, 12, 8));
  };
  const Material mine = test::concrete(true);
  auto sim = simulation(mine);
  sim->step(3);
  const std::string path = dir.file("c.h5");
  write_checkpoint(path, make_checkpoint(*sim));
  const Checkpoint c = read_checkpoint(path);
  const auto message = [&](const Material& m, const Checkpoint& k) {
    auto other = simulation(m);
    try {
      restore_checkpoint(*other, k, path);
    } catch (const Error& e) {
      CHECK(other->step_count() == 0);
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(message(mine, c) == "no error");
  // It named the operators, by two equal counts ("checkpoint: 172 bonds; this simulation:
  // 172 bonds"): the material sets them, and the message names its values.
  Material stiffer = mine, stronger = mine, denser = mine;
  stiffer.E = 30e9;
  stronger.strength = 5e6;
  denser.rho = 2500;
  CHECK(message(stiffer, c) ==
        "checkpoint '" + path +
            "' does not belong to this simulation: its material differs: E = "
            "3.2e+10 Pa in the checkpoint, 3e+10 Pa in this simulation; its parameters and "
            "operators differ too. Restore it into a simulation built by the same script with the "
            "same "
            "parameters");
  CHECK(contains(message(stronger, c),
                 "its material differs: strength = 4500000 Pa in the checkpoint, 5e+06 Pa in this "
                 "simulation"));
  CHECK(contains(message(denser, c),
                 "its material differs: rho = 2450 kg/m^3 in the checkpoint, 2500 kg/m^3"));
  // A checkpoint of an older lpm describes the material by E and nu only, to 6 digits: the
  // message says that the difference lies in what it does not record, and 6 digits of nu =
  // 1/3 agree with all of them.
  Material third = mine, third_stronger = mine;
  third.nu = third_stronger.nu = 1.0 / 3.0;
  third_stronger.strength = 5e6;
  auto sim3 = simulation(third);
  Checkpoint old = make_checkpoint(*sim3);
  for (auto& part : old.fingerprint)
    if (part.name == "material") part.description = "E = 3.2e+10 Pa, nu = 0.333333";
  CHECK(message(third, old) == "no error");
  CHECK(contains(
      message(third_stronger, old),
      "its material differs (checkpoint: E = 3.2e+10 Pa, nu = 0.333333; this simulation: E = "
      "3.2e+10 Pa, nu = 0.3333333333333333, rho = 2450 kg/m^3, strength = 5e+06 Pa, Gf = 3 "
      "J/m^2): the values the checkpoint records agree, so one of rho, strength, Gf differs"));
  Material third_stiffer = third;
  third_stiffer.E = 30e9;
  CHECK(contains(message(third_stiffer, old),
                 "its material differs: E = 3.2e+10 Pa in the checkpoint, 3e+10 Pa"));
}

TEST_CASE("checkpoint files: atomic replacement, clear errors") {
  TempDir dir("ckpt_files");
  auto sim = plate_simulation();
  const std::string path = dir.file("c.h5");
  write_checkpoint(path, make_checkpoint(*sim));
  sim->step(5);
  write_checkpoint(path, make_checkpoint(*sim));  // replaces it
  CHECK(read_checkpoint(path).state.step == 5);
  std::size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path)) entries += e.is_regular_file();
  CHECK(entries == 1);  // no temporary left behind
  {
    lpm::test::Reader r(path);  // what h5py sees
    CHECK(r.attribute_string("/", "format") == "lpm-checkpoint");
    CHECK(r.attribute_int("/", "step") == 5);
    CHECK(r.shape("/state/u") == std::vector<hsize_t>{1600, 2});
  }
  // A failed write leaves the previous checkpoint whole.
  CHECK_THROWS_WITH_AS(write_checkpoint(dir.file("missing/c.h5"), make_checkpoint(*sim)),
                       doctest::Contains("checkpoint '"), Error);
  CHECK_THROWS_WITH_AS(read_checkpoint(dir.file("none.h5")), doctest::Contains("no such file"), Error);
  {
    OutputMeta meta;
    OutputFile not_a_checkpoint(dir.file("run.h5"), meta, Vec::Zero(4));
  }
  CHECK_THROWS_WITH_AS(read_checkpoint(dir.file("run.h5")),
                       doctest::Contains("not an lpm checkpoint"), Error);
  std::ofstream(dir.file("text.h5")) << "not HDF5\n";
  CHECK_THROWS_WITH_AS(read_checkpoint(dir.file("text.h5")), doctest::Contains("cannot open the file"),
                       Error);
}

TEST_CASE("a checkpoint's rows: what a process of a distributed run reads of it") {
  // read_checkpoint with rows reads particles [first, first + count) of the fields alone
  // (a process's part, so that none holds the whole state); they must be the whole read's
  // rows, and a serial simulation refuses them.
  TempDir dir("ckpt_rows");
  const std::string path = plate_checkpoint(dir, 30);
  const Checkpoint whole = read_checkpoint(path);
  const CheckpointRows rows{613, 240};
  const Checkpoint part = read_checkpoint(path, &rows);
  const SimulationState& w = whole.state;
  const SimulationState& p = part.state;
  CHECK(p.rows_begin == 613);
  CHECK(p.particles == 1600);
  CHECK(p.u == w.u.segment(2 * 613, 2 * 240));
  CHECK(p.v == w.v.segment(2 * 613, 2 * 240));
  CHECK((p.D == w.D.segment(613, 240)).all());
  CHECK((p.sigma_t == w.sigma_t.segment(613, 240)).all());
  CHECK(w.D.segment(613, 240).maxCoeff() > 0);  // the rows hold damage: the test sees the fields
  CHECK(p.step == w.step);
  CHECK(p.boundary == w.boundary);
  CHECK(p.trackers == w.trackers);
  const CheckpointRows beyond{1500, 101};
  CHECK_THROWS_WITH_AS(read_checkpoint(path, &beyond),
                       doctest::Contains("has 1600 rows, not [1500, 1601)"), Error);
  auto other = plate_simulation();
  CHECK_THROWS_WITH_AS(restore_checkpoint(*other, part, path),
                       doctest::Contains("not the whole body"), Error);
  CHECK_THROWS_WITH_AS(write_checkpoint(dir.file("d.h5"), part),
                       doctest::Contains("written by all its processes together"), Error);
}

TEST_CASE("a resumed output file keeps the checkpoint's rows and frames and drops the rest") {
  TempDir dir("ckpt_resume");
  const std::string path = dir.file("run.h5");
  OutputMeta meta;
  const Vec X = Vec::LinSpaced(6, 0.0, 5.0);  // 3 particles in 2D
  const Vec field = Vec::Constant(3, 7.0);
  {
    OutputFile f(path, meta, X);
    f.add_series("time", 1, "s");
    f.add_series("tip", 2, "m");
    for (int i = 0; i < 5; ++i) {
      const double row[3] = {double(i), 10.0 * i, 20.0 * i};
      f.append_series(row);
    }
    for (int k = 0; k < 3; ++k) f.write_fields(k * 1.0, k * 10, {{"damage", field.data(), 3, 1}});
    f.write_summary("done", 1.0);
  }
  {
    // The checkpoint saw 3 rows and 2 frames; the run went on to 5 and 3 before it stopped.
    OutputFile f = OutputFile::resume(path, 3, 2, 3, 2, {"damage"});
    f.add_series("time", 1, "s");
    f.add_series("tip", 2, "m");
    CHECK(f.series_length() == 3);
    CHECK(f.frame_count() == 2);
    const double row[3] = {30.0, 31.0, 32.0};
    f.append_series(row);
    f.write_fields(9.0, 90, {{"damage", field.data(), 3, 1}});
  }
  {
    lpm::test::Reader r(path);
    CHECK(r.values("/series/time") == std::vector<double>{0, 1, 2, 30});
    CHECK(r.values("/series/tip") == std::vector<double>{0, 0, 10, 20, 20, 40, 31, 32});
    CHECK(r.attribute_double("/fields/2", "time") == 9.0);  // the new frame 2, not the old one
    CHECK_FALSE(r.exists("/fields/3"));
    CHECK_FALSE(r.has_attribute("/summary", "done"));  // the continued run writes it again
  }
  {
    OutputFile f = OutputFile::resume(path, 3, 2, 4, 3, {"damage"});
    CHECK_THROWS_WITH_AS(f.add_series("tip", 3), doctest::Contains("has 4 x 2 values"), Error);
  }
  {
    OutputFile f = OutputFile::resume(path, 3, 2, 9, 3, {"damage"});  // more rows than it has
    CHECK_THROWS_WITH_AS(f.add_series("time", 1), doctest::Contains("needs 9 x 1"), Error);
  }
  CHECK_THROWS_WITH_AS(OutputFile::resume(path, 3, 2, 0, 5, {}),
                       doctest::Contains("frame /fields/3 of the checkpoint is missing"), Error);
  CHECK_THROWS_WITH_AS(OutputFile::resume(dir.file("gone.h5"), 3, 2, 0, 0, {}),
                       doctest::Contains("does not exist"), Error);
  CHECK_THROWS_WITH_AS(OutputFile::resume(path, 4, 2, 0, 0, {}),
                       doctest::Contains("another lattice"), Error);
}

}  // TEST_SUITE
