// Checkpoint files (docs/output.md, "Checkpoint and restart"): the whole evolving state of a
// simulation (SimulationState), the fingerprint of what it was built from, and what the
// front end keeps beside it (the Lua layer's output cursor and persisted tables), in one
// HDF5 file that h5py reads:
//   /            format = "lpm-checkpoint", format_version, version, step, time, dt
//   /state       u, v, crack_normal (particles x dim), damage, stress_history (particles), boundary;
//                attribute external_work; /state/trackers/<k>: CrackTracker::save()
//   /fingerprint one int64 attribute per part (the FNV-1a hash's bits) and <part>_about
//   /extra       the front end's number and string attributes
// A checkpoint is written to a temporary file beside the target, synced and renamed over
// it, so a run killed at any moment leaves the previous checkpoint or the new one, whole.
// Under mpirun the processes write it together (CheckpointWriters): rank 0 everything but
// the particle fields, then every process its own rows of them, collectively; no process
// holds the whole state. The file is the serial one.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "engine/dynamics/simulation.hpp"
#include "engine/io/output_paths.hpp"

namespace lpm {

struct Checkpoint {
  SimulationState state;
  double time = 0.0, dt = 0.0;
  int dim = 2;
  std::vector<FingerprintPart> fingerprint;
  std::map<std::string, double> numbers;     // /extra
  std::map<std::string, std::string> text;   // /extra
};

// Under mpirun (Simulation::state) the fields are this process's owned rows.
Checkpoint make_checkpoint(const Simulation& sim);

// The processes that write one checkpoint (a distributed run; a parallel HDF5 build,
// LPM_HDF5_PARALLEL): comm points at their MPI_Comm, root is true on its rank 0 alone. Each
// passes the same checkpoint but for the fields, which are its rows [rows_begin, rows_begin
// + D.size()) of state.particles; the rows of all processes cover the body once, in order.
// Null comm: one process, whose fields are the whole body's.
struct CheckpointWriters {
  const void* comm = nullptr;
  bool root = true;
};

// Throws lpm::Error naming the path and the reason (one line) when it cannot be written;
// the file at path is then untouched. With writers, collective: every process throws the
// same error. The path is checked first (output_paths.hpp): refused when it is another file
// of this run, another run's, or not a regular file; `held` is the claim of a checkpoint the
// run writes again and again (sim:output's checkpoint_every), under which it then goes.
void write_checkpoint(const std::string& path, const Checkpoint& checkpoint,
                      const CheckpointWriters& writers = {}, const PathClaim* held = nullptr);
// Throws lpm::Error when the file is missing or is not an lpm checkpoint. With `rows`
// ({first, count}), only those particles' rows of the fields are read (a process of a
// distributed run reads the rows its part covers; SimulationState::rows_begin).
struct CheckpointRows {
  Index first = 0, count = 0;
};
Checkpoint read_checkpoint(const std::string& path, const CheckpointRows* rows = nullptr);
// Checks the checkpoint's fingerprint against the simulation's, then restores the state.
// A mismatch throws lpm::Error naming the first part that differs, with both descriptions;
// the simulation is then unchanged.
void restore_checkpoint(Simulation& sim, const Checkpoint& checkpoint, const std::string& path);

}  // namespace lpm
