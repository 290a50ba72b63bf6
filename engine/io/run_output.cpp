#include "engine/io/run_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "engine/io/fields.hpp"

namespace lpm {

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

namespace {
// Under mpirun every process writes its rows of one file collectively (parallel HDF5,
// OutputRows); serially the whole body's.
Vec owned_rows(const Simulation& sim, const Vec& local, int width) {
  const Halo* halo = sim.halo();
  if (!halo) return local;
  return local.segment(halo->owned_begin() * width,
                       (halo->owned_end() - halo->owned_begin()) * width);
}

OutputFile open_file(const OutputSpec& spec, Simulation& sim, const OutputMeta& meta,
                     const std::optional<OutputRows>& rows) {
  const Vec& X = sim.body().lattice().reference_position();
  if (rows) {
    OutputMeta owned = meta;
    for (auto& field : owned.particle_fields) field.second = owned_rows(sim, field.second, 1);
    return OutputFile(spec.path, owned, owned_rows(sim, X, sim.dim()), *rows);
  }
  return OutputFile(spec.path, meta, X);
}
}  // namespace

RunOutput::RunOutput(OutputSpec spec, Simulation& sim, const OutputMeta& meta,
                     std::optional<OutputRows> rows)
    : spec_(std::move(spec)), file_(open_file(spec_, sim, meta, rows)), dt_(sim.dt()) {}

namespace {
OutputFile resume_file(const OutputSpec& spec, Simulation& sim, const Checkpoint& c,
                       const std::optional<OutputRows>& distributed) {
  const auto rows = static_cast<Index>(c.numbers.at("output.rows"));
  const auto frames = static_cast<int>(c.numbers.at("output.frames"));
  return OutputFile::resume(spec.path, whole_particles(sim), sim.dim(), rows, frames, spec.fields,
                            distributed ? &*distributed : nullptr);
}
}  // namespace

RunOutput::RunOutput(OutputSpec spec, Simulation& sim, const Checkpoint& c,
                     const std::string& checkpoint_path, std::optional<OutputRows> rows)
    : spec_(std::move(spec)), file_(resume_file(spec_, sim, c, rows)), dt_(sim.dt()) {
  char line[96];
  std::snprintf(line, sizeof line, "continued at step %lld (t = %.9g s) from ",
                static_cast<long long>(sim.step_count()), sim.time());
  file_.note_restart(line + checkpoint_path);
  const auto& n = c.numbers;
  resumed_ = true;
  start_time_ = n.at("output.start_time");
  next_row_ = static_cast<Index>(n.at("output.next_row"));
  next_frame_ = static_cast<Index>(n.at("output.next_frame"));
  row_k_ = static_cast<long>(n.at("output.row_k"));
  frame_k_ = static_cast<long>(n.at("output.frame_k"));
  last_row_step_ = static_cast<Index>(n.at("output.last_row_step"));
}

void RunOutput::save_cursor(Checkpoint& c) const {
  auto& n = c.numbers;
  n["output.started"] = started_ ? 1.0 : 0.0;
  n["output.start_time"] = start_time_;
  n["output.next_row"] = static_cast<double>(next_row_);
  n["output.next_frame"] = static_cast<double>(next_frame_);
  n["output.row_k"] = static_cast<double>(row_k_);
  n["output.frame_k"] = static_cast<double>(frame_k_);
  n["output.last_row_step"] = static_cast<double>(last_row_step_);
  n["output.rows"] = static_cast<double>(file_.series_length());
  n["output.frames"] = static_cast<double>(file_.frame_count());
  c.text["output.path"] = spec_.path;
  c.text["output.spec"] = spec_text(spec_);
}

std::string RunOutput::spec_text(const OutputSpec& spec_) {
  std::string s = "fields =";
  for (const auto& f : spec_.fields) s += " " + f;
  char buf[128];
  std::snprintf(buf, sizeof buf, "; every = %a; series_every = %a", spec_.every.value_or(0.0),
                spec_.series_every);
  return s + buf;
}

Index RunOutput::step_at(double t) const {
  // time = step * dt exactly; a sample is due at the first step within 1e-9 dt of t.
  return static_cast<Index>(std::ceil(t / dt_ - 1e-9));
}

void RunOutput::start(Simulation& sim, const std::vector<ReactionProbe>& reactions) {
  declare_series(sim, reactions);
  started_ = true;
  if (resumed_) return;  // the cursor and the rows up to it came from the checkpoint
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

void RunOutput::declare_series(Simulation& sim, const std::vector<ReactionProbe>& reactions) {
  const int dim = sim.dim();
  file_.add_series("time", 1, "s");
  file_.add_series("kinetic_energy", 1, "J");
  file_.add_series("strain_energy", 1, "J");
  file_.add_series("external_work", 1, "J");
  file_.add_series("dissipated_energy", 1, "J/m");
  contact_ = sim.contact() != nullptr;
  if (contact_) file_.add_series("contact_energy", 1, "J");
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
  if (contact_) row_[c++] = e.contact;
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
  for (const auto& name : spec_.fields) {  // this process's rows (all of them serially)
    const int w = field_width(name, dim);
    storage.push_back(owned_rows(sim, own_field_values(sim, name), w));
    fields.push_back(FieldData{name, storage.back().data(), storage.back().size() / w, w});
  }
  file_.write_fields(sim.time(), sim.step_count(), fields);
}

}  // namespace lpm
