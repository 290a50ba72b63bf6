// The processes of a run under mpirun (a -DLPM_WITH_MPI=ON build; docs/ARCHITECTURE.md,
// "Distributed runs"). Every process runs the same script: each builds its band of the body's
// layers (Lattice::band) and sets of its own particles; a simulation holds this process's
// part (engine/distributed/), and the Lua API shows whole-body counts and fields, summed or
// gathered from their owners. Rank 0 prints and writes files. In a serial build, or with
// one process, all of this is the plain serial run.
#pragma once
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/dynamics/simulation.hpp"
#include "engine/io/fields.hpp"
#include "engine/io/output_hdf5.hpp"
#include "engine/matrix/static_solver.hpp"

struct lua_State;

namespace lpm::scripting {

// Starts and stops MPI and PETSc around main (no-ops in a serial build). init returns the
// number of processes.
int init_processes(int* argc, char*** argv);
void finalize_processes();
int process_rank();
int process_count();
inline bool is_root() { return process_rank() == 0; }
// After an error seen on this process: prints the message once on `stream`. When every
// process failed (the usual case: the same script, the same error) they agree within 3 s
// on a side communicator, rank 0 prints and this returns: the caller ends the run
// normally (exit code 1). When only some failed, the others may wait in a collective for
// ever, so those that failed print their message (with their rank) and MPI_Abort ends every
// process.
void fail_processes(const std::string& message, std::FILE* stream);

// The first line of every Lua call that communicates (the calls marked "Collective" here and
// the bindings that use them, docs/lua-api.md "lpm.rank"): every process must make the same
// such calls in the same order, and one made on some processes only (under
// `if lpm.rank == 0`) would wait in MPI for ever. Here the processes first agree, on a
// communicator of their own, on the call's name and number in the script's sequence of them:
// - the same on all: the call goes on;
// - different: every process throws the same lpm::Error naming both calls and script lines;
// - some processes not here within LPM_COLLECTIVE_TIMEOUT seconds (default 60; 0: no
//   limit): this process prints its call and that the others did not reach it, and
//   MPI_Abort ends the run.
// `name` is the call as the script writes it ("sim:get"). Nothing serially or with one
// process; with several, one small non-blocking reduction per call (never per step).
// end_collectives: the same agreement after the script's last line, so that a collective
// call that the others skipped is reported by name (rather than missed by the run file's
// collective close, which would wait). False, with `error` set, on a mismatch.
#ifdef LPM_WITH_MPI
void enter_collective(lua_State* L, const char* name);
bool end_collectives(std::string* error);
#else
inline void enter_collective(lua_State*, const char*) {}
inline bool end_collectives(std::string*) { return true; }
#endif

// The lattice lpm.body builds: the whole one with one process, else this process's band of
// layers along the slowest axis (band_layers), so that no process holds the whole body.
// Collective.
Lattice make_lattice(int dim, double spacing, const std::vector<double>& box, int slowest);

// The sum of `n` over the processes (n itself serially). Collective.
Index process_sum(Index n);
// Global indices of a set's members on a band or part (its owned particles, in increasing
// order), gathered from every process in rank order: the whole set in increasing order.
// The set itself serially. Collective.
std::vector<Index> whole_set(const Lattice& lattice, const std::vector<Index>& members);

// The simulation of a body: the whole body with one process, else this process's part of
// its band (make_lattice). Collective.
std::unique_ptr<Simulation> make_simulation(const Body& body, const SimulationOptions& options);

// Work that rank 0 alone does (a checkpoint file, a picture): fn runs there, and every
// process then learns whether it failed and throws the same lpm::Error, so no process waits
// in a collective for one that has failed, and none reads a file before it is complete.
// Serially fn just runs. Collective.
void on_root(const std::function<void()>& fn);

// Work every process does on its own particles (a predicate or value function of the
// script called per particle): when it throws on any process, every process throws the
// same error (that of the lowest failing rank, of the same kind: a Lua callback's error, a
// bad argument or an lpm::Error), so the run ends normally on all with that message rather
// than by MPI_Abort. Serially fn just runs. Collective.
void on_every_process(const std::function<void()>& fn);

// Rank 0's text on every process (the text itself serially). Collective.
std::string root_text(const std::string& text);

// whole_field, root_field, part_field, whole_index, whole_particles: engine/io/fields.hpp.

// The rows this process writes of a collectively written run file (engine/io/output_hdf5.hpp),
// or nothing serially.
std::optional<OutputRows> output_rows(const Simulation& sim);

// sim:solve_static of a distributed simulation: the problem on the part's own particles
// (its sets' members; `forces` the whole body's), solved on the parts by PETSc KSP
// (engine/distributed/ksp_static.hpp).
struct PartsSolution {
  Vec displacement;  // the part's dofs
  std::vector<double> reaction_totals;
  double residual = 0.0;
  Index constrained = 0;
};
PartsSolution solve_static_parts(Simulation& sim, const StaticProblem& problem);

// sim:solve_quasi_static of a distributed simulation: the load steps on the parts (KSP
// solves, engine/distributed/ksp_static.hpp). Each step leaves its displacement and damage
// in the simulation; the report's solution holds the reaction totals and the residual.
class PartsQuasiStatic {
 public:
  PartsQuasiStatic(Simulation& sim, const StaticProblem& problem,
                   const QuasiStaticOptions& options);
  ~PartsQuasiStatic();
  LoadStepReport step(double load_factor);
  Index constrained() const;  // prescribed dofs over every process

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lpm::scripting
