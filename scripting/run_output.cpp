#include "scripting/run_output.hpp"

#include <cmath>

#include "scripting/fields.hpp"

namespace lpm::scripting {

const std::vector<std::string>& output_field_names() {
  static const std::vector<std::string> names{"displacement", "velocity", "damage",
                                              "stress",       "force",    "position"};
  return names;
}

double dissipated_energy(Simulation& sim, TrackerLength which) {
  const auto& gf = sim.body().material().fracture_energy;
  if (!gf) return 0.0;
  double length = 0.0;
  for (int k = 0; k < sim.crack_tracker_count(); ++k) {
    const CrackTracker& t = sim.crack_tracker(k);
    length += which == TrackerLength::Eq12 ? t.length() : t.path_length();
  }
  return *gf * length;  // Eq. 12
}

RunOutput::RunOutput(OutputSpec spec, Simulation& sim, const OutputMeta& meta)
    : spec_(std::move(spec)),
      file_(spec_.path, meta, sim.body().lattice().reference_position()),
      dt_(sim.dt()) {}

Index RunOutput::step_at(double t) const {
  // time = step * dt exactly; a sample is due at the first step within 1e-9 dt of t.
  return static_cast<Index>(std::ceil(t / dt_ - 1e-9));
}

void RunOutput::start(Simulation& sim, const std::vector<ReactionProbe>& reactions) {
  const int dim = sim.dim();
  file_.add_series("time", 1, "s");
  file_.add_series("kinetic_energy", 1, "J");
  file_.add_series("strain_energy", 1, "J");
  file_.add_series("external_work", 1, "J");
  file_.add_series("dissipated_energy", 1, "J/m");
  trackers_ = sim.crack_tracker_count();
  for (int k = 0; k < trackers_; ++k) {
    const std::string base = "crack/" + sim.crack_tracker(k).name();
    file_.add_series(base + "/tip", dim, "m");
    file_.add_series(base + "/speed", 1, "m/s");
    file_.add_series(base + "/length", 1, "m");
    file_.add_series(base + "/path_length", 1, "m");
    file_.add_series(base + "/speed_fit", 1, "m/s");
  }
  reactions_ = reactions.size();
  for (const auto& r : reactions) file_.add_series("reaction/" + r.name, 1, "N");
  row_.assign(static_cast<std::size_t>(file_.series_width()), 0.0);

  started_ = true;
  start_time_ = sim.time();
  const Index now = sim.step_count();
  write_row(sim, reactions);
  row_k_ = 1;
  next_row_ = std::max(now + 1, step_at(start_time_ + spec_.series_every));
  next_frame_ = -1;
  if (spec_.every && !spec_.fields.empty()) {
    write_frame(sim);
    frame_k_ = 1;
    next_frame_ = std::max(now + 1, step_at(start_time_ + *spec_.every));
  }
}

Index RunOutput::steps_to_next(const Simulation& sim) const {
  const Index now = sim.step_count();
  Index next = next_row_;
  if (next_frame_ >= 0) next = std::min(next, next_frame_);
  return std::max<Index>(1, next - now);
}

void RunOutput::after_steps(Simulation& sim, const std::vector<ReactionProbe>& reactions) {
  const Index now = sim.step_count();
  if (now >= next_row_) {
    write_row(sim, reactions);
    // Samples closer together than dt (series_every < dt) give one row per step.
    while (step_at(start_time_ + static_cast<double>(row_k_) * spec_.series_every) <= now) ++row_k_;
    next_row_ = step_at(start_time_ + static_cast<double>(row_k_) * spec_.series_every);
  }
  if (next_frame_ >= 0 && now >= next_frame_) {
    write_frame(sim);
    while (step_at(start_time_ + static_cast<double>(frame_k_) * *spec_.every) <= now) ++frame_k_;
    next_frame_ = step_at(start_time_ + static_cast<double>(frame_k_) * *spec_.every);
  }
}

void RunOutput::final_row(Simulation& sim, const std::vector<ReactionProbe>& reactions) {
  if (started_ && last_row_step_ != sim.step_count()) write_row(sim, reactions);
}

void RunOutput::write_row(Simulation& sim, const std::vector<ReactionProbe>& reactions) {
  const int dim = sim.dim();
  const Energies e = sim.energy();
  std::size_t c = 0;
  row_[c++] = sim.time();
  row_[c++] = e.kinetic;
  row_[c++] = e.strain;
  row_[c++] = e.external_work;
  row_[c++] = dissipated_energy(sim);
  for (int k = 0; k < trackers_; ++k) {
    CrackTracker& t = sim.crack_tracker(k);
    for (int a = 0; a < dim; ++a) row_[c++] = t.tip()[a];
    row_[c++] = t.sample_speed(sim.time());  // Eq. 11 over the window since the last row
    row_[c++] = t.length();
    row_[c++] = t.path_length();
    row_[c++] = t.speed();  // the fit over the tracker's window, at this step
  }
  for (std::size_t r = 0; r < reactions_; ++r) row_[c++] = reactions[r].value(sim);
  file_.append_series(row_.data());
  last_row_step_ = sim.step_count();
}

void RunOutput::write_frame(Simulation& sim) {
  const int dim = sim.dim();
  std::vector<Vec> storage;
  storage.reserve(spec_.fields.size());
  std::vector<FieldData> fields;
  for (const auto& name : spec_.fields) {
    storage.push_back(field_values(sim, name));
    const int w = field_width(name, dim);
    fields.push_back(FieldData{name, storage.back().data(), sim.particles(), w});
  }
  file_.write_fields(sim.time(), sim.step_count(), fields);
}

}  // namespace lpm::scripting
