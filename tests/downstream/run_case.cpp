// A case run through the installed engine's run driver without Lua (engine/dynamics/run.hpp):
// a notched concrete plate pulled at one edge, its energies written to a run file every 25
// steps with a damage frame every 100, and a checkpoint every 150 steps. A second simulation
// restored from the checkpoint and run to the same end has the uninterrupted run's
// displacement, velocity and damage bit for bit (the checkpoint contract, docs/output.md).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "engine/dynamics/run.hpp"
#include "engine/io/checkpoint.hpp"
#include "engine/io/output_hdf5.hpp"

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

// The run file: a series row (time, kinetic, strain, external work) every `every` steps and
// a damage frame every 4 rows, as a user's observer of the run driver.
class EnergyFile final : public lpm::RunObserver {
 public:
  EnergyFile(const std::string& path, const lpm::Simulation& sim, lpm::Index every)
      : file_(path, meta(sim), sim.body().lattice().reference_position()), every_(every) {
    file_.add_series("time", 1, "s");
    file_.add_series("energy", 3, "J");
  }
  lpm::Index steps_to_next(const lpm::Simulation& sim) const override {
    return every_ - sim.step_count() % every_;
  }
  void after_steps(lpm::Simulation& sim) override {
    if (sim.step_count() % every_ != 0) return;
    const lpm::Energies e = sim.energy();
    const double row[4] = {sim.time(), e.kinetic, e.strain, e.external_work};
    file_.append_series(row);
    if (sim.step_count() % (4 * every_) == 0)
      file_.write_fields(sim.time(), sim.step_count(),
                         {{"damage", sim.damage().data(), sim.particles(), 1}});
  }
  const lpm::OutputFile& file() const { return file_; }

 private:
  static lpm::OutputMeta meta(const lpm::Simulation& sim) {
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
  lpm::OutputFile file_;
  lpm::Index every_;
};

bool same(const lpm::Vec& a, const lpm::Vec& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}
}  // namespace

int main() {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("lpm_downstream_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string checkpoint = (dir / "run.checkpoint.h5").string();
  const lpm::Index steps = 400;

  lpm::Simulation sim(plate());
  lpm::Run run(sim);
  EnergyFile out((dir / "run.h5").string(), sim, 25);
  run.add_observer(&out);
  run.set_checkpoints(
      150, [&](lpm::Simulation& s) { lpm::write_checkpoint(checkpoint, lpm::make_checkpoint(s)); });
  int callbacks = 0;
  run.on_step(100, [&](lpm::Simulation&) { ++callbacks; });
  run.advance(steps, std::nan(""));

  // Restored at step 300 (the last checkpoint), and run to the same end.
  lpm::Simulation again(plate());
  lpm::restore_checkpoint(again, lpm::read_checkpoint(checkpoint), checkpoint);
  const lpm::Index restored_at = again.step_count();
  lpm::Run rest(again);
  rest.advance(steps - restored_at, std::nan(""));

  const double max_damage = sim.damage().maxCoeff();
  const bool identical = same(sim.displacement(), again.displacement()) &&
                         same(sim.velocity(), again.velocity()) &&
                         (sim.damage() == again.damage()).all();
  std::printf(
      "lpm %s run driver: %d steps, %lld rows, %d frames, %d callbacks, max damage %.3f, restored "
      "at "
      "step %lld and continued: %s\n",
      LPM_VERSION, static_cast<int>(sim.step_count()),
      static_cast<long long>(out.file().series_length()), out.file().frame_count(), callbacks,
      max_damage, static_cast<long long>(restored_at), identical ? "identical" : "DIFFERENT");
  fs::remove_all(dir);
  const bool ok = identical && restored_at == 300 && out.file().series_length() == steps / 25 &&
                  out.file().frame_count() == 4 && callbacks == 4 && max_damage > 0;
  return ok ? 0 : 1;
}
