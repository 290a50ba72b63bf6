#include "scripting/distributed.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>

#ifdef LPM_WITH_MPI
#include <petscsys.h>

#include "engine/distributed/ksp_static.hpp"
#include "engine/distributed/partition.hpp"
#include "engine/distributed/petsc_halo.hpp"
#include "engine/io/root_work.hpp"
#include "scripting/lua_support.hpp"
#endif

namespace lpm::scripting {

#ifdef LPM_WITH_MPI
namespace {
bool started = false;
MPI_Comm error_comm = MPI_COMM_NULL;  // only for fail_processes' agreement
MPI_Comm call_comm = MPI_COMM_NULL;   // only for enter_collective's, with several processes
MPI_Comm petsc_inner = MPI_COMM_NULL;
long long collective_calls = 0;     // this process's so far (enter_collective)
double call_timeout = 60.0;         // s, LPM_COLLECTIVE_TIMEOUT; 0: no limit
std::string timeout_error;          // a bad LPM_COLLECTIVE_TIMEOUT, raised by the first call
std::FILE* report_stream = stderr;  // the process's stderr, before rank > 0 silences it

void read_call_timeout() {
  const char* text = std::getenv("LPM_COLLECTIVE_TIMEOUT");
  if (!text) return;
  char* end = nullptr;
  const double t = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(t) || t < 0)
    timeout_error = std::string("the environment's LPM_COLLECTIVE_TIMEOUT='") + text +
                    "': a number of seconds >= 0 expected (0 waits without limit)";
  else
    call_timeout = t;
}
}  // namespace

int init_processes(int* argc, char*** argv) {
  (void)argc;
  (void)argv;
  // Only under a launcher (mpirun sets these): a plain `lpm run` of this build stays the
  // serial process, without MPI's singleton daemon or PETSc's signal handlers.
  if (!std::getenv("OMPI_COMM_WORLD_SIZE") && !std::getenv("PMI_SIZE") && !std::getenv("PMIX_RANK"))
    return 1;
  // lpm's own handling of Ctrl-C, SIGPIPE, ... stays (PETSc would print a crash banner).
  PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr);
  if (PetscInitializeNoArguments() != 0) throw Error("PETSc could not be initialised");
  started = true;
  MPI_Comm_dup(MPI_COMM_WORLD, &error_comm);
  if (process_count() > 1) {
    MPI_Comm_dup(MPI_COMM_WORLD, &call_comm);
    read_call_timeout();
    const int fd = dup(STDERR_FILENO);
    if (std::FILE* f = fd >= 0 ? fdopen(fd, "w") : nullptr) report_stream = f;
  }
  // PETSc's own duplicate of the world, held until the end: otherwise destroying the last
  // PETSc object on one process (Lua collecting a simulation there first) frees it there,
  // and the next object created duplicates it again, collectively, on that process alone.
  PetscCommDuplicate(PETSC_COMM_WORLD, &petsc_inner, nullptr);
  return process_count();
}

void finalize_processes() {
  if (!started) return;
  if (error_comm != MPI_COMM_NULL) MPI_Comm_free(&error_comm);
  if (call_comm != MPI_COMM_NULL) MPI_Comm_free(&call_comm);
  if (petsc_inner != MPI_COMM_NULL) PetscCommDestroy(&petsc_inner);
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
    for (int k = 0; k < 300 && !all; ++k) {  // up to 3 s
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

namespace {
// Where this process is, for the messages: "in sim:get (case.lua:12, collective call #5)".
std::string call_place(lua_State* L, const char* name, long long number) {
  if (!L)
    return "at the end of the script (after " + std::to_string(number - 1) + " collective call" +
           (number == 2 ? ")" : "s)");
  luaL_where(L, 1);  // the script line that made the call: "case.lua:12: ", or ""
  std::string where = lua_tostring(L, -1);
  lua_pop(L, 1);
  if (where.size() >= 2)
    where = restore_chunk_path(where.substr(0, where.size() - 2), context(L)->script_path) + ", ";
  return std::string("in ") + name + " (" + where + "collective call #" + std::to_string(number) +
         ")";
}

// A name's code for the agreement (FNV-1a), kept below 2^62 so that it negates exactly.
long long name_code(const char* name) {
  unsigned long long h = 14695981039346656037ull;
  for (const char* c = name; *c; ++c) h = (h ^ static_cast<unsigned char>(*c)) * 1099511628211ull;
  return static_cast<long long>(h >> 2);
}

// Polls the agreement until every process has joined it: false after call_timeout. The
// processes reach a call within moments of each other, so the first milliseconds spin (a
// sleep would delay every call); a longer wait sleeps 1 ms between looks.
bool joined_in_time(MPI_Request& request) {
  const auto start = std::chrono::steady_clock::now();
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return true;
    const double waited =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (call_timeout > 0 && waited > call_timeout) return false;
    if (waited > 2e-3) usleep(1000);
  }
}

// Every process's place (call_place), gathered on call_comm after the agreement found them
// different; and the first process whose call is not process 0's.
std::string mismatch_message(const std::string& mine, long long code) {
  const int size = process_count();
  std::vector<long long> codes(size);
  MPI_Allgather(&code, 1, MPI_LONG_LONG, codes.data(), 1, MPI_LONG_LONG, call_comm);
  int length = static_cast<int>(mine.size());
  std::vector<int> lengths(size), offsets(size, 0);
  MPI_Allgather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, call_comm);
  for (int r = 1; r < size; ++r) offsets[r] = offsets[r - 1] + lengths[r - 1];
  std::string all(static_cast<std::size_t>(offsets.back() + lengths.back()), '\0');
  MPI_Allgatherv(mine.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(),
                 MPI_CHAR, call_comm);
  int other = 1;
  while (other < size - 1 && codes[other] == codes[0]) ++other;
  const auto place = [&](int r) { return all.substr(offsets[r], lengths[r]); };
  return "collective call mismatch: process 0 is " + place(0) + " while process " +
         std::to_string(other) + " is " + place(other) +
         ": every process must make the same collective calls in the same order (is one made on "
         "some processes only, e.g. under `if lpm.rank == 0`? docs/lua-api.md, lpm.rank)";
}

// enter_collective and end_collectives: "" when every process is in this call, else the
// mismatch message (the same on all).
std::string agree_on_call(lua_State* L, const char* name) {
  const long long number = ++collective_calls, code = name_code(name);
  long long v[4] = {number, -number, code, -code};  // minima and (negated) maxima
  MPI_Request request;
  MPI_Iallreduce(MPI_IN_PLACE, v, 4, MPI_LONG_LONG, MPI_MIN, call_comm, &request);
  if (!joined_in_time(request)) {
    const int rank = process_rank(), size = process_count();
    std::fprintf(
        report_stream,
        "lpm (process %d of %d): the other processes did not reach this collective call "
        "within %g s: this process is %s. Is a collective call made on some processes only "
        "(e.g. under `if lpm.rank == 0`, or in a step callback)? Every process must make the same "
        "collective calls "
        "in the same order (docs/lua-api.md, lpm.rank); LPM_COLLECTIVE_TIMEOUT sets the "
        "wait in seconds\n",
        rank, size, call_timeout, call_place(L, name, number).c_str());
    std::fflush(report_stream);
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  if (v[0] == -v[1] && v[2] == -v[3]) return "";
  return mismatch_message(call_place(L, name, number), code);
}
}  // namespace

void enter_collective(lua_State* L, const char* name) {
  if (call_comm == MPI_COMM_NULL) return;  // one process
  if (!timeout_error.empty()) throw Error(timeout_error);
  const std::string mismatch = agree_on_call(L, name);
  if (!mismatch.empty()) throw Error(mismatch);
}

bool end_collectives(std::string* error) {
  if (call_comm == MPI_COMM_NULL || !timeout_error.empty()) return true;
  const std::string mismatch = agree_on_call(nullptr, "the end of the script");
  if (mismatch.empty()) return true;
  *error = "lpm: " + mismatch;
  return false;
}

void on_every_process(const std::function<void()>& fn) {
  if (process_count() == 1) {
    fn();
    return;
  }
  enum Kind : int { kNone = 0, kCallback, kArgument, kError };
  int kind = kNone, arg = 0;
  std::string message;
  std::exception_ptr mine;
  try {
    fn();
  } catch (const LuaCallbackError& e) {
    kind = kCallback, message = e.what(), mine = std::current_exception();
  } catch (const ArgError& e) {
    kind = kArgument, arg = e.arg(), message = e.what(), mine = std::current_exception();
  } catch (const std::exception& e) {
    kind = kError, message = e.what(), mine = std::current_exception();
  }
  const int rank = process_rank(), size = process_count();
  int first = kind == kNone ? size : rank;
  MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, PETSC_COMM_WORLD);
  if (first == size) return;
  int head[3] = {kind, arg, static_cast<int>(message.size())};  // the first failing rank's
  MPI_Bcast(head, 3, MPI_INT, first, PETSC_COMM_WORLD);
  message.resize(static_cast<std::size_t>(head[2]));
  MPI_Bcast(message.data(), head[2], MPI_CHAR, first, PETSC_COMM_WORLD);
  if (rank == first) std::rethrow_exception(mine);
  if (head[0] == kCallback) throw LuaCallbackError(message);
  if (head[0] == kArgument) throw ArgError(head[1], message);
  throw Error(message);
}

std::string root_text(const std::string& text) {
  if (process_count() == 1) return text;
  int length = static_cast<int>(text.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, PETSC_COMM_WORLD);
  std::string out = process_rank() == 0 ? text : std::string(static_cast<std::size_t>(length), '\0');
  if (length > 0) MPI_Bcast(out.data(), length, MPI_CHAR, 0, PETSC_COMM_WORLD);
  return out;
}

void on_root(const std::function<void()>& fn) {
  if (process_count() == 1) {
    fn();
    return;
  }
  on_root_of(&PETSC_COMM_WORLD, process_rank() == 0, fn);
}

Lattice make_lattice(int dim, double spacing, const std::vector<double>& box, int slowest) {
  if (process_count() == 1) return Lattice(dim, spacing, box, slowest);
  // A band can fail on some processes only (a middle band has two ghost layers, an end band
  // one, against the size limit): then every process has the error.
  std::optional<Lattice> band;
  on_every_process([&] {
    const auto [first, last] =
        band_layers(Lattice::layers(dim, spacing, box, slowest), process_rank(), process_count());
    band.emplace(Lattice::band(dim, spacing, box, first, last, slowest));
  });
  return std::move(*band);
}

Index process_sum(Index n) {
  if (process_count() == 1) return n;
  long long x = n;
  MPI_Allreduce(MPI_IN_PLACE, &x, 1, MPI_LONG_LONG, MPI_SUM, PETSC_COMM_WORLD);
  return static_cast<Index>(x);
}

std::vector<Index> whole_set(const Lattice& lattice, const std::vector<Index>& members) {
  if (process_count() == 1) return members;
  const int size = process_count();
  long long owned = lattice.owned_end() - lattice.owned_begin(), offset = 0;
  MPI_Exscan(&owned, &offset, 1, MPI_LONG_LONG, MPI_SUM, PETSC_COMM_WORLD);
  if (process_rank() == 0) offset = 0;  // MPI_Exscan leaves rank 0's undefined
  std::vector<long long> mine(members.size());
  for (std::size_t k = 0; k < members.size(); ++k)
    mine[k] = offset + (members[k] - lattice.owned_begin());
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(size), displs(size, 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, PETSC_COMM_WORLD);
  for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<long long> all(static_cast<std::size_t>(displs.back() + counts.back()));
  MPI_Allgatherv(mine.data(), n, MPI_LONG_LONG, all.data(), counts.data(), displs.data(),
                 MPI_LONG_LONG, PETSC_COMM_WORLD);
  return std::vector<Index>(all.begin(), all.end());
}

std::unique_ptr<Simulation> make_simulation(const Body& body, const SimulationOptions& options) {
  if (process_count() == 1) return std::make_unique<Simulation>(Body(body), options);
  auto part = distribute(body, PETSC_COMM_WORLD);
  return std::make_unique<Simulation>(std::move(part.body), options, part.halo);
}

namespace {
const PetscHalo& petsc_halo(const Simulation& sim) {
  const auto* halo = dynamic_cast<const PetscHalo*>(sim.halo());
  LPM_REQUIRE(halo, "a distributed solve needs a distributed simulation");
  return *halo;
}

// The problem read on the part (its sets' owned members, in local indices), with the whole
// body's forces replaced by the part's.
StaticProblem part_problem(const Simulation& sim, const StaticProblem& problem) {
  StaticProblem p = problem;
  if (problem.forces.size()) p.forces = part_field(sim, problem.forces, sim.dim());
  return p;
}
}  // namespace

PartsSolution solve_static_parts(Simulation& sim, const StaticProblem& problem) {
  const PartStaticSolution s = solve_static_part(sim.body(), sim.operators(), petsc_halo(sim),
                                                 part_problem(sim, problem), sim.damage());
  return {s.displacement, s.reaction_totals, s.residual, s.constrained};
}

struct PartsQuasiStatic::Impl {
  Simulation& sim;
  PartQuasiStaticSolver solver;
  Index constrained = 0;
};

PartsQuasiStatic::PartsQuasiStatic(Simulation& sim, const StaticProblem& problem,
                                   const QuasiStaticOptions& options)
    : impl_(new Impl{sim, PartQuasiStaticSolver(sim.body(), sim.operators(), petsc_halo(sim),
                                                *sim.damage_law(), part_problem(sim, problem),
                                                options, sim.oriented_H_S())}) {
  impl_->solver.set_crack_normals(sim.crack_normal());
  impl_->solver.set_damage(sim.damage());
}

PartsQuasiStatic::~PartsQuasiStatic() = default;

LoadStepReport PartsQuasiStatic::step(double load_factor) {
  const PartLoadStep r = impl_->solver.step(load_factor);
  impl_->sim.set_displacement(impl_->solver.displacement());
  if (impl_->sim.oriented_H_S())
    impl_->sim.set_damage(impl_->solver.damage(), impl_->solver.crack_normals());
  else
    impl_->sim.set_damage(impl_->solver.damage());
  impl_->constrained = r.solution.constrained;
  LoadStepReport out;
  out.load_factor = r.load_factor;
  out.iterations = r.iterations;
  out.damage_change = r.damage_change;
  out.converged = r.converged;
  out.max_damage = r.max_damage;
  out.solution.reaction_totals = r.solution.reaction_totals;
  out.solution.residual = r.solution.residual;
  return out;
}

Index PartsQuasiStatic::constrained() const { return impl_->constrained; }
#else
PartsSolution solve_static_parts(Simulation&, const StaticProblem&) {
  throw Error("a distributed static solve needs the distributed build (-DLPM_WITH_MPI=ON)");
}
struct PartsQuasiStatic::Impl {};
PartsQuasiStatic::PartsQuasiStatic(Simulation&, const StaticProblem&, const QuasiStaticOptions&) {
  throw Error("a distributed quasi-static solve needs the distributed build (-DLPM_WITH_MPI=ON)");
}
PartsQuasiStatic::~PartsQuasiStatic() = default;
LoadStepReport PartsQuasiStatic::step(double) { return {}; }
Index PartsQuasiStatic::constrained() const { return 0; }
int init_processes(int*, char***) { return 1; }
void finalize_processes() {}
int process_rank() { return 0; }
int process_count() { return 1; }
void fail_processes(const std::string& message, std::FILE* stream) {
  std::fprintf(stream, "%s\n", message.c_str());
}
void on_root(const std::function<void()>& fn) { fn(); }
void on_every_process(const std::function<void()>& fn) { fn(); }
std::string root_text(const std::string& text) { return text; }
Lattice make_lattice(int dim, double spacing, const std::vector<double>& box, int slowest) {
  return Lattice(dim, spacing, box, slowest);
}
Index process_sum(Index n) { return n; }
std::vector<Index> whole_set(const Lattice&, const std::vector<Index>& members) { return members; }
std::unique_ptr<Simulation> make_simulation(const Body& body, const SimulationOptions& options) {
  return std::make_unique<Simulation>(Body(body), options);
}
#endif

std::optional<OutputRows> output_rows(const Simulation& sim) {
  const Halo* halo = sim.halo();
  if (!halo) return std::nullopt;
  OutputRows rows;
#ifdef LPM_WITH_MPI
  rows.comm = &PETSC_COMM_WORLD;
#endif
  rows.first = halo->global_index(halo->owned_begin());
  rows.count = halo->owned_end() - halo->owned_begin();
  rows.total = halo->global_count();
  rows.root = halo->rank() == 0;
  return rows;
}

}  // namespace lpm::scripting
