#include "scripting/distributed.hpp"

#include <cstdlib>

#include <unistd.h>

#ifdef LPM_WITH_MPI
#include <petscsys.h>

#include "engine/distributed/petsc_halo.hpp"
#endif

namespace lpm::scripting {

#ifdef LPM_WITH_MPI
namespace {
bool started = false;
MPI_Comm error_comm = MPI_COMM_NULL;  // only for fail_processes' agreement
}

int init_processes(int* argc, char*** argv) {
  if (PetscInitializeNoArguments() != 0) throw Error("PETSc could not be initialised");
  (void)argc;
  (void)argv;
  started = true;
  MPI_Comm_dup(MPI_COMM_WORLD, &error_comm);
  return process_count();
}

void finalize_processes() {
  if (!started) return;
  if (error_comm != MPI_COMM_NULL) MPI_Comm_free(&error_comm);
  PetscFinalize();
  started = false;
}

int process_rank() {
  if (!started) return 0;
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r;
}

int process_count() {
  if (!started) return 1;
  int s = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &s);
  return s;
}

void fail_processes(const std::string& message, std::FILE* stream) {
  const int rank = process_rank(), size = process_count();
  if (rank == 0) {
    std::fprintf(stream, "%s\n", message.c_str());
    std::fflush(stream);
  }
  if (size > 1) {
    MPI_Request request;
    MPI_Ibarrier(error_comm, &request);
    int all = 0;
    for (int k = 0; k < 100 && !all; ++k) {  // up to a second
      MPI_Test(&request, &all, MPI_STATUS_IGNORE);
      if (!all) usleep(10000);
    }
    if (!all) {
      if (rank != 0) {
        std::fprintf(stream, "lpm (process %d of %d): %s\n", rank, size, message.c_str());
        std::fflush(stream);
      }
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
  }
}

std::unique_ptr<Simulation> make_simulation(const Body& whole, const SimulationOptions& options) {
  if (process_count() == 1) return std::make_unique<Simulation>(Body(whole), options);
  auto part = distribute(whole, PETSC_COMM_WORLD);
  return std::make_unique<Simulation>(std::move(part.body), options, part.halo);
}
#else
int init_processes(int*, char***) { return 1; }
void finalize_processes() {}
int process_rank() { return 0; }
int process_count() { return 1; }
void fail_processes(const std::string& message, std::FILE* stream) {
  std::fprintf(stream, "%s\n", message.c_str());
}
std::unique_ptr<Simulation> make_simulation(const Body& whole, const SimulationOptions& options) {
  return std::make_unique<Simulation>(Body(whole), options);
}
#endif

Vec whole_field(const Simulation& sim, const Vec& local, int width) {
  const Halo* halo = sim.halo();
  if (!halo) return local;
  const std::vector<double> all = halo->all_gather(local.data() + halo->owned_begin() * width, width);
  return Eigen::Map<const Vec>(all.data(), static_cast<Index>(all.size()));
}

Vec part_field(const Simulation& sim, const Vec& whole, int width) {
  const Halo* halo = sim.halo();
  if (!halo) return whole;
  Vec part(halo->local_count() * width);
  for (Index q = 0; q < halo->local_count(); ++q)
    part.segment(q * width, width) = whole.segment(halo->global_index(q) * width, width);
  return part;
}

Index whole_particles(const Simulation& sim) {
  return sim.halo() ? sim.halo()->global_count() : sim.particles();
}

}  // namespace lpm::scripting
