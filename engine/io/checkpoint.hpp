// Checkpoint files (docs/output.md, "Checkpoint and restart"): the whole evolving state of a
// simulation (SimulationState), the fingerprint of what it was built from, and what the
// front end keeps beside it (the Lua layer's output cursor and persisted tables), in one
// HDF5 file that h5py reads:
//   /            format = "lpm-checkpoint", format_version, version, step, time, dt
//   /state       u, v (particles x dim), damage, stress_history (particles), boundary;
//                attribute external_work; /state/trackers/<k>: CrackTracker::save()
//   /fingerprint one int64 attribute per part (the FNV-1a hash's bits) and <part>_about
//   /extra       the front end's number and string attributes
// A checkpoint is written to a temporary file beside the target, synced and renamed over
// it, so a run killed at any moment leaves the previous checkpoint or the new one, whole.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "engine/dynamics/simulation.hpp"

namespace lpm {

struct Checkpoint {
  SimulationState state;
  double time = 0.0, dt = 0.0;
  int dim = 2;
  std::vector<FingerprintPart> fingerprint;
  std::map<std::string, double> numbers;     // /extra
  std::map<std::string, std::string> text;   // /extra
};

Checkpoint make_checkpoint(const Simulation& sim);
// Throws lpm::Error naming the path and the reason (one line) when it cannot be written;
// the file at path is then untouched.
void write_checkpoint(const std::string& path, const Checkpoint& checkpoint);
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
