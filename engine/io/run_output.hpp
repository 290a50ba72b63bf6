// What sim:output asks for, on top of lpm::OutputFile: the series sampled every
// series_every of simulated time, the field frames every `every`, both counted in steps
// (time = step * dt exactly), so the run loop can step straight to the next sample.
#pragma once
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/dynamics/run.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/io/checkpoint.hpp"
#include "engine/io/output_hdf5.hpp"

namespace lpm {

// sim:reaction{...}: the reaction force of a set along an axis (a stress sum), or the
// constraint force of a velocity condition.
struct ReactionProbe {
  std::string name;
  SetId set = 0;
  int axis = 0;
  int velocity_bc = -1;  // >= 0: Simulation::constraint_force of this condition
  double value(Simulation& sim) const {
    return velocity_bc >= 0 ? sim.constraint_force(velocity_bc) : sim.reaction(set, axis);
  }
};

struct OutputSpec {
  std::string path;
  std::optional<double> every;      // field frames [s]; none: no frames
  std::vector<std::string> fields;  // output field names
  double series_every = 0.0;        // [s] (sim:output's default: 10 dt)
};

// The fields an output frame may hold.
const std::vector<std::string>& output_field_names();

class RunOutput {
 public:
  // Opens (creates) the file: throws lpm::Error naming the path when it cannot be written.
  // rows: what this process writes of a file written together by a distributed run's
  // processes (collective; the caller has checked that rank 0 can write the path); none
  // serially.
  RunOutput(OutputSpec spec, Simulation& sim, const OutputMeta& meta,
            std::optional<OutputRows> rows = std::nullopt);
  // Continues the file of a run restored from a checkpoint: the cursor saved by
  // save_cursor() (the rows and frames written up to it stay; later ones are dropped).
  // checkpoint_path goes into the file's "restarts" attribute.
  RunOutput(OutputSpec spec, Simulation& sim, const Checkpoint& cursor,
            const std::string& checkpoint_path, std::optional<OutputRows> rows = std::nullopt);

  // The sampling cursor and the spec, as checkpoint extras ("output.*"); spec_text() is
  // what a resumed output must match.
  void save_cursor(Checkpoint& c) const;
  static std::string spec_text(const OutputSpec& spec);
  // A checkpoint saved after the output's first row: the file is continued, not created.
  static bool has_cursor(const Checkpoint& c) {
    const auto it = c.numbers.find("output.started");
    return c.text.count("output.path") && it != c.numbers.end() && it->second != 0.0;
  }

  bool started() const { return started_; }
  const OutputSpec& spec() const { return spec_; }
  OutputFile& file() { return file_; }

  // Before the first step after sim:output: declares the series (one column set per crack
  // tracker and reaction the simulation has now) and writes the first row and frame.
  void start(Simulation& sim, const std::vector<ReactionProbe>& reactions);
  // Steps from now until the next row or frame is due (>= 1).
  Index steps_to_next(const Simulation& sim) const;
  // After steps: writes the row and frame that are due.
  void after_steps(Simulation& sim, const std::vector<ReactionProbe>& reactions);
  // A row now, unless one was written at this step already (the end of sim:run).
  void final_row(Simulation& sim, const std::vector<ReactionProbe>& reactions);

  Index rows() const { return file_.series_length(); }
  int frames() const { return file_.frame_count(); }

 private:
  void write_row(Simulation& sim, const std::vector<ReactionProbe>& reactions);
  void write_frame(Simulation& sim);
  void declare_series(Simulation& sim, const std::vector<ReactionProbe>& reactions);
  // The first step whose time is at or after t.
  Index step_at(double t) const;

  OutputSpec spec_;
  OutputFile file_;
  double dt_ = 0.0;
  bool started_ = false;
  bool resumed_ = false;  // start() declares the series and keeps the restored cursor
  double start_time_ = 0.0;
  Index next_row_ = 0, next_frame_ = 0;  // steps
  long row_k_ = 0, frame_k_ = 0;         // samples taken since start
  Index last_row_step_ = -1;
  int trackers_ = 0;
  bool contact_ = false;  // a contact_energy column
  std::size_t reactions_ = 0;
  std::vector<double> row_;
};

// Which length of a crack tracker (engine/dynamics/diagnostics.hpp): the Eq. 12 path or the
// resampled path.
enum class TrackerLength { Eq12, Path };

// Gf x the sum of the trackers' lengths (Eq. 12 by default, per unit depth) [J/m]; 0 for an
// elastic material.
double dissipated_energy(Simulation& sim, TrackerLength which = TrackerLength::Eq12);

// A run file as an observer of the run driver (engine/dynamics/run.hpp): the first row and
// frame before the first step, the samples as they fall due, a last row at the end of an
// advance to a time. output and reactions must outlive it.
class RunFileObserver final : public RunObserver {
 public:
  RunFileObserver(RunOutput& output, const std::vector<ReactionProbe>& reactions)
      : output_(output), reactions_(reactions) {}
  void prepare(Simulation& sim) override {
    if (!output_.started()) output_.start(sim, reactions_);
  }
  Index steps_to_next(const Simulation& sim) const override { return output_.steps_to_next(sim); }
  void after_steps(Simulation& sim) override { output_.after_steps(sim, reactions_); }
  void at_end(Simulation& sim) override { output_.final_row(sim, reactions_); }

 private:
  RunOutput& output_;
  const std::vector<ReactionProbe>& reactions_;
};

}  // namespace lpm
