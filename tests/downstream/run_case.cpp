// A case run through the installed engine's run driver without Lua (engine/dynamics/run.hpp):
// a notched concrete plate pulled at one edge, sim:output's run file (engine/io/run_output.hpp:
// a series row every 25 steps, a damage frame every 100) and a checkpoint every 150 steps. A
// second simulation restored from the checkpoint and run to the same end has the
// uninterrupted run's displacement, velocity and damage bit for bit (the checkpoint contract,
// docs/output.md), and its continued run file the same rows and frames.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/dynamics/run.hpp"
#include "engine/io/checkpoint.hpp"
#include "engine/io/output_hdf5.hpp"
#include "engine/io/run_output.hpp"

namespace {
lpm::Body plate() {
  lpm::Material concrete;
  concrete.E = 32e9;
  concrete.nu = 0.2;
  concrete.rho = 2450.0;
  concrete.strength = 4.5e6;
  concrete.fracture_energy = 3.0;
  const double a = 1e-3;
  lpm::Lattice lattice(2, a, {0.0, 0.0, 30 * a, 20 * a});
  lattice.remove_particles(
      [&](const double* x) { return x[0] < 10 * a && std::abs(x[1] - 10 * a) < 0.6 * a; });
  lpm::Body body(std::move(lattice), concrete, lpm::Model::PlaneStress, 0.01);
  const lpm::SetId bottom = body.lattice().add_set([&](const double* x) { return x[1] < a; });
  const lpm::SetId top = body.lattice().add_set([&](const double* x) { return x[1] > 19 * a; });
  body.velocity_bc(bottom, 1, lpm::ramp(-2.0, 5e-6));
  body.velocity_bc(top, 1, lpm::ramp(2.0, 5e-6));
  return body;
}

lpm::OutputMeta meta(const lpm::Simulation& sim) {
  lpm::OutputMeta m;
  m.dim = sim.dim();
  m.model = "plane_stress";
  m.spacing = sim.body().spacing();
  m.thickness = sim.body().thickness();
  m.E = sim.body().material().E;
  m.nu = sim.body().material().nu;
  m.rho = sim.body().material().rho;
  return m;
}

// The run file of sim:output: a series row every 25 steps, a damage frame every 100.
lpm::OutputSpec spec(const std::string& path, const lpm::Simulation& sim) {
  lpm::OutputSpec s;
  s.path = path;
  s.every = 100 * sim.dt();
  s.fields = {"damage"};
  s.series_every = 25 * sim.dt();
  return s;
}

bool same(const lpm::Vec& a, const lpm::Vec& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}
}  // namespace

int main() {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("lpm_downstream_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string checkpoint = (dir / "run.checkpoint.h5").string();
  const std::string run_file = (dir / "run.h5").string(), again_file = (dir / "again.h5").string();
  const lpm::Index steps = 400;
  const std::vector<lpm::ReactionProbe> reactions;

  lpm::Simulation sim(plate());
  lpm::Run run(sim);
  lpm::Index rows = 0;
  int frames = 0;
  {
    lpm::RunOutput out(spec(run_file, sim), sim, meta(sim));
    lpm::RunFileObserver observer(out, reactions);
    run.add_observer(&observer);
    run.set_checkpoints(150, [&](lpm::Simulation& s) {
      lpm::Checkpoint c = lpm::make_checkpoint(s);
      out.save_cursor(c);  // the run file's cursor: a restart continues the file
      lpm::write_checkpoint(checkpoint, c);
    });
    int callbacks = 0;
    run.on_step(100, [&](lpm::Simulation&) { ++callbacks; });
    run.advance(steps, std::nan(""));
    rows = out.rows();
    frames = out.frames();
    if (callbacks != 4) return 1;
  }

  // Restored at step 300 (the last checkpoint) into a copy of the run file as it was then
  // (rows and frames past the cursor are dropped), and run to the same end.
  fs::copy_file(run_file, again_file);
  lpm::Simulation again(plate());
  const lpm::Checkpoint c = lpm::read_checkpoint(checkpoint);
  lpm::restore_checkpoint(again, c, checkpoint);
  const lpm::Index restored_at = again.step_count();
  lpm::Index rows_again = 0;
  int frames_again = 0;
  {
    lpm::RunOutput out(spec(again_file, again), again, c, checkpoint);
    lpm::RunFileObserver observer(out, reactions);
    lpm::Run rest(again);
    rest.add_observer(&observer);
    rest.advance(steps - restored_at, std::nan(""));
    rows_again = out.rows();
    frames_again = out.frames();
  }

  const double max_damage = sim.damage().maxCoeff();
  const bool identical = same(sim.displacement(), again.displacement()) &&
                         same(sim.velocity(), again.velocity()) &&
                         (sim.damage() == again.damage()).all();
  std::printf(
      "lpm %s run driver: %d steps, %lld rows, %d frames, max damage %.3f, restored at step %lld "
      "and continued: %s, its run file %lld rows, %d frames\n",
      LPM_VERSION, static_cast<int>(sim.step_count()), static_cast<long long>(rows), frames,
      max_damage, static_cast<long long>(restored_at), identical ? "identical" : "DIFFERENT",
      static_cast<long long>(rows_again), frames_again);
  fs::remove_all(dir);
  // Rows at steps 0, 25, ..., 400 and frames at 0, 100, ..., 400 (RunOutput samples the start).
  const bool ok = identical && restored_at == 300 && rows == steps / 25 + 1 && frames == 5 &&
                  rows_again == rows && frames_again == frames && max_damage > 0;
  return ok ? 0 : 1;
}
