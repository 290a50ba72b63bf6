// Strong scaling of a distributed run (docs/scaling.md, tools/scaling_report.py): one scene
// on however many processes mpirun starts, each with the threads OMP_NUM_THREADS gives.
//   mpirun -n N lpm_bench_distributed SCENE DP STEPS REPS [no-overlap]
// SCENE: kw (Kalthoff-Winkler plate, 2D, damage on) or block3d (a 3D concrete block
// stretched along z, damage on). Prints one JSON line on rank 0: the median over REPS of the
// slowest process's wall time per step, the measured halo bytes per step and the time the
// slowest process waited in the exchanges' ends, and the median time of one exchange of u
// alone (after a barrier). no-overlap: the exchanges back to back
// (SimulationOptions::overlap_exchanges = false), the same bits.
#include <mpi.h>
#include <sys/resource.h>
#include <petscsys.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "engine/core/parallel.hpp"
#include "engine/distributed/petsc_halo.hpp"
#include "engine/dynamics/simulation.hpp"

using namespace lpm;

namespace {
Body scene(const std::string& name, double dp) {
  if (name == "kw") {  // cases/kalthoff_winkler.lua
    Material steel;
    steel.E = 190e9, steel.nu = 0.3, steel.rho = 8000;
    steel.strength = 1.9e9, steel.fracture_energy = 22130;
    Body body(Lattice(2, dp, {0, 0, 0.100, 0.200}), steel, Model::PlaneStress, 0.009);
    body.lattice().remove_particles([&](const double* x) {
      return x[0] < 0.050 && ((x[1] < 0.075 && x[1] > 0.075 - dp) || (x[1] > 0.125 && x[1] < 0.125 + dp));
    });
    const SetId impact = body.lattice().add_set([&](const double* x) { return x[0] < dp && x[1] > 0.075 && x[1] < 0.125; });
    body.velocity_bc(impact, 0, ramp(16.5, 1e-6));
    return body;
  }
  if (name == "block3d") {  // 50 x 50 x 100 mm of concrete, ends pulled apart at 1 m/s
    Material concrete;
    concrete.E = 32e9, concrete.nu = 0.2, concrete.rho = 2450;
    concrete.strength = 4.5e6, concrete.fracture_energy = 3;
    Body body(Lattice(3, dp, {0, 0, 0, 0.050, 0.050, 0.100}), concrete, Model::ThreeD);
    const SetId bottom = body.lattice().add_set([&](const double* x) { return x[2] < dp; });
    const SetId top = body.lattice().add_set([&](const double* x) { return x[2] > 0.100 - dp; });
    body.velocity_bc(bottom, 2, -1.0);
    body.velocity_bc(top, 2, 1.0);
    return body;
  }
  throw Error("unknown scene " + name + " (kw or block3d)");
}
}  // namespace

int main(int argc, char** argv) {
  PetscInitialize(&argc, &argv, nullptr, nullptr);
  int rank = 0, size = 1;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  int code = 0;
  try {
    LPM_REQUIRE(argc == 5 || (argc == 6 && std::string(argv[5]) == "no-overlap"),
                "usage: lpm_bench_distributed SCENE DP STEPS REPS [no-overlap]");
    const std::string name = argv[1];
    const double dp = std::atof(argv[2]);
    const long steps = std::atol(argv[3]), reps = std::atol(argv[4]);
    const Body whole = scene(name, dp);
    auto part = distribute(whole, PETSC_COMM_WORLD);
    const std::shared_ptr<PetscHalo> halo = part.halo;
    SimulationOptions options;
    options.damage = true;
    options.overlap_exchanges = argc == 5;
    Simulation sim(std::move(part.body), options, halo);
    sim.step(5);  // warm-up: first touch, caches
    std::vector<double> per_step;
    const double bytes0 = halo->bytes_received();
    const long ex0 = halo->exchanges();
    const double wait0 = halo->seconds_waiting();
    for (long r = 0; r < reps; ++r) {
      MPI_Barrier(PETSC_COMM_WORLD);
      const auto t0 = std::chrono::steady_clock::now();
      sim.step(steps);
      double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      MPI_Allreduce(MPI_IN_PLACE, &t, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
      per_step.push_back(t / static_cast<double>(steps));
    }
    std::sort(per_step.begin(), per_step.end());
    double traffic[3] = {(halo->bytes_received() - bytes0) / static_cast<double>(steps * reps),
                         static_cast<double>(halo->ghost_count()), 0.0};
    MPI_Allreduce(MPI_IN_PLACE, traffic, 2, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    double rss = static_cast<double>(usage.ru_maxrss) * 1024.0;  // peak resident bytes, largest process
    MPI_Allreduce(MPI_IN_PLACE, &rss, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
    double wait = (halo->seconds_waiting() - wait0) / static_cast<double>(steps * reps);
    MPI_Allreduce(MPI_IN_PLACE, &wait, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
    const long ex1 = halo->exchanges();
    // One exchange alone: u's ghosts after a barrier, so that no process's lateness counts.
    std::vector<double> field(static_cast<std::size_t>(halo->local_count()) * whole.dim(), 1.0), single;
    for (int k = 0; k < 101; ++k) {
      MPI_Barrier(PETSC_COMM_WORLD);
      const auto t0 = std::chrono::steady_clock::now();
      halo->update_ghosts(field.data(), whole.dim());
      double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      MPI_Allreduce(MPI_IN_PLACE, &t, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
      single.push_back(t);
    }
    std::sort(single.begin(), single.end());
    const double per_exchange_step = static_cast<double>(ex1 - ex0) / static_cast<double>(steps * reps);
    if (rank == 0)
      std::printf(
          "{\"scene\": \"%s\", \"dp\": %g, \"particles\": %lld, \"ranks\": %d, \"threads\": %d, "
          "\"steps\": %ld, \"reps\": %ld, \"seconds_per_step\": %.6e, \"min_seconds_per_step\": %.6e, "
          "\"halo_bytes_per_step\": %.6e, \"ghosts\": %.0f, \"exchanges_per_step\": %.3f, \"dim\": %d, "
          "\"peak_rss_bytes\": %.0f, \"nonlocal\": %d, \"overlap\": %d, \"wait_seconds_per_step\": %.6e, \"exchange_seconds\": %.6e}\n",
          name.c_str(), dp, static_cast<long long>(whole.lattice().count()), size, threads(), steps, reps,
          per_step[per_step.size() / 2], per_step.front(), traffic[0], traffic[1], per_exchange_step,
          whole.dim(), rss, sim.bonds() > 0 && bond_stiffness(whole.material(), whole.model(), dp, whole.thickness()).T != 0.0 ? 1 : 0,
          options.overlap_exchanges ? 1 : 0, wait, single[single.size() / 2]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank %d: %s\n", rank, e.what());
    code = 1;
  }
  PetscFinalize();
  return code;
}
