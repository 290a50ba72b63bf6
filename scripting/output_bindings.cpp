// sim:output, sim:summary, sim:snapshot and the checkpoints of lpm.simulation (sim:checkpoint,
// sim:restore, sim:persist, the restart of sim:output{restart=}): what a run writes. The run
// loop and the other methods are in simulation_bindings.cpp.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "engine/io/fields.hpp"
#include "engine/io/snapshot.hpp"
#include "scripting/distributed.hpp"
#include "scripting/persist.hpp"
#include "scripting/sim_handle.hpp"

namespace lpm::scripting {

// ---- checkpoints (capture and write_checkpoint_file serve the run loop too: sim_handle.hpp)

std::string reactions_text(const SimHandle& h) {
  std::string s;
  for (const auto& r : h.reactions)
    s += r.name + ":" + std::to_string(r.set) + ":" + std::to_string(r.axis) + ":" +
         std::to_string(r.velocity_bc) + ";";
  return s;
}

// The simulation's state with what the Lua layer keeps beside it: the output cursor, the
// reactions, the persisted tables (and saved ones not persisted again yet).
Checkpoint capture(lua_State* L, SimHandle& h) {
  Checkpoint c = make_checkpoint(*h.sim);
  if (h.output) h.output->save_cursor(c);
  c.text["lua.reactions"] = reactions_text(h);
  c.text["script"] = context(L)->script_path;
  for (const auto& [name, text] : h.restored_tables) c.text["table." + name] = text;
  for (const auto& [name, ref] : h.persisted) {
    ensure_stack(L, 2);
    ref->push(L);
    c.text["table." + name] = save_table(L, -1, name);
    lua_pop(L, 1);
  }
  return c;
}

namespace {
void restore_into(lua_State* L, SimHandle& h, const Checkpoint& c, const std::string& path) {
  if (h.output)
    throw lpm::Error("sim:restore must come before sim:output: this simulation writes '" +
                     h.output->spec().path +
                     "' already, and a restored run continues the checkpoint's output instead");
  restore_checkpoint(*h.sim, c, path);
  h.restored_tables.clear();
  for (const auto& [key, text] : c.text)
    if (key.rfind("table.", 0) == 0) h.restored_tables[key.substr(6)] = text;
  for (const auto& [name, ref] : h.persisted) {
    auto it = h.restored_tables.find(name);
    if (it == h.restored_tables.end()) continue;
    ensure_stack(L, 2);
    ref->push(L);
    load_table_into(L, -1, it->second, name);
    lua_pop(L, 1);
    h.restored_tables.erase(it);
  }
  h.resume.reset();
  if (RunOutput::has_cursor(c)) {
    h.resume = std::make_unique<Checkpoint>();  // the cursor only, not the fields
    h.resume->numbers = c.numbers;
    h.resume->text = c.text;
  }
  const auto r = c.text.find("lua.reactions");
  h.expected_reactions = r == c.text.end() ? reactions_text(h) : r->second;
  h.restored_from = path;
}
}  // namespace

// Under mpirun every process holds its own rows of the state (Simulation::state): they
// write the file together, in the serial layout. It is complete, or every process has the
// error, before any returns (collective). A path that is sim:output's checkpoint goes under
// its claim; any other is checked against the run's files.
void write_checkpoint_file(const SimHandle& h, const std::string& path, const Checkpoint& c) {
  CheckpointWriters writers;
  if (const auto rows = output_rows(*h.sim)) writers = {rows->comm, rows->root};
  write_checkpoint(path, c, writers, &h.checkpoint_claim);
}

namespace {
// What a process reads of a checkpoint's fields: all of them serially; under mpirun the rows
// its part covers (its ghosts and owned particles, contiguous in the body's order), so that
// no process holds the whole state. Everything else is read first: a checkpoint of a body of
// another size is then read without rows, and restore_checkpoint's fingerprint refuses it on
// every process alike. Collective under mpirun (a failure is every process's).
Checkpoint read_checkpoint_for(const Simulation& sim, const std::string& path) {
  const Halo* halo = sim.halo();
  if (!halo) return read_checkpoint(path);
  Checkpoint c;
  on_every_process([&] {
    const CheckpointRows none{0, 0};
    c = read_checkpoint(path, &none);
    if (c.state.particles != halo->global_count()) return;
    const Index first = halo->global_index(0), last = halo->global_index(halo->local_count() - 1);
    const CheckpointRows rows{first, last + 1 - first};
    c = read_checkpoint(path, &rows);
  });
  return c;
}
}  // namespace

int sim_checkpoint(lua_State* L) {
  enter_collective(L, "sim:checkpoint");
  SimHandle& h = check_sim(L);
  const std::string path = check_string(L, 2);
  if (path.empty()) throw ArgError(2, "a file name expected, got ''");
  if (h.run->busy())
    throw lpm::Error(
        "sim:checkpoint cannot be called from a step callback: the step is not "
        "complete there (use sim:output{checkpoint_every = ...})");
  write_checkpoint_file(h, path, capture(L, h));
  return 0;
}

int sim_restore(lua_State* L) {
  enter_collective(L, "sim:restore");
  SimHandle& h = check_sim(L);
  const std::string path = check_string(L, 2);
  if (h.run->busy()) throw lpm::Error("sim:restore cannot be called from a step callback");
  restore_into(L, h, read_checkpoint_for(*h.sim, path), path);
  return 0;
}

int sim_persist(lua_State* L) {
  SimHandle& h = check_sim(L);
  const std::string name = check_string(L, 2);
  if (name.empty()) throw ArgError(2, "a name expected, got ''");
  check_table(L, 3);
  for (const auto& p : h.persisted)
    if (p.first == name) throw ArgError(2, "a table named '" + name + "' is persisted already");
  save_table(L, 3, name);  // fails now, not at the first checkpoint, on what cannot be saved
  auto it = h.restored_tables.find(name);
  if (it != h.restored_tables.end()) {
    load_table_into(L, 3, it->second, name);
    h.restored_tables.erase(it);
  }
  h.persisted.emplace_back(name, std::make_unique<LuaRef>(L, 3));
  return 0;
}

// ---- output ------------------------------------------------------------------------------

namespace {
// "run.h5" -> "run.checkpoint.h5"
std::string checkpoint_path_for(const std::string& output) {
  const bool h5 = output.size() > 3 && output.compare(output.size() - 3, 3, ".h5") == 0;
  return (h5 ? output.substr(0, output.size() - 3) : output) + ".checkpoint.h5";
}
}  // namespace

namespace {
std::string parameters_text(const ScriptContext& ctx) {
  std::string s;
  for (const auto& [k, v] : ctx.params) s += (s.empty() ? "" : " ") + k + "=" + v;
  return s;
}
}  // namespace

namespace {
// An interval of sim:output [s] no run reaches the end of (more than kMaxSteps steps) is
// refused: its step count would not fit an Index.
void check_interval(const Options& o, const char* name, double seconds, const Simulation& sim) {
  if (seconds / sim.dt() > static_cast<double>(kMaxSteps))
    o.fail(name, format_short(seconds) + " s is " + format_short(seconds / sim.dt()) +
                     " steps of dt = " + format_short(sim.dt()) +
                     " s, more than a run takes (2^53 steps, docs/lua-api.md)");
}
}  // namespace

namespace {
// The fields and sampling of sim:output{...}.
OutputSpec read_output_spec(const Options& o, const Simulation& sim) {
  OutputSpec spec;
  spec.path = o.string("file");
  if (spec.path.empty()) o.fail("file", "a file name expected, got ''");
  spec.fields = {"displacement", "velocity", "damage", "stress"};
  if (o.has("fields")) spec.fields = o.strings("fields");
  const auto& valid = output_field_names();
  for (std::size_t i = 0; i < spec.fields.size(); ++i) {
    if (std::find(valid.begin(), valid.end(), spec.fields[i]) == valid.end())
      o.fail("fields", unknown_name("field", spec.fields[i], valid));
    for (std::size_t j = 0; j < i; ++j)
      if (spec.fields[j] == spec.fields[i])
        o.fail("fields", "'" + spec.fields[i] + "' given twice");
  }
  spec.every = o.opt_number("every");
  if (spec.every && !(std::isfinite(*spec.every) && *spec.every > 0))
    o.fail("every", "must be > 0, got " + format_number(*spec.every));
  if (spec.every) check_interval(o, "every", *spec.every, sim);
  if (!spec.every && !spec.fields.empty())
    o.fail("every",
           "the interval between field frames [s] expected, got nil (or give fields = {})");
  spec.series_every = 10 * sim.dt();
  if (auto se = o.opt_number("series_every")) {
    if (!(std::isfinite(*se) && *se > 0))
      o.fail("series_every", "must be > 0, got " + format_number(*se));
    check_interval(o, "series_every", *se, sim);
    spec.series_every = *se;
  }

  return spec;
}
}  // namespace

namespace {
// sim:output{checkpoint_every=, checkpoint=}: the step interval and file of the checkpoints.
void read_checkpoint_options(const Options& o, SimHandle& h, const OutputSpec& spec) {
  const Simulation& sim = *h.sim;
  if (auto every = o.opt_number("checkpoint_every")) {
    if (!(std::isfinite(*every) && *every > 0))
      o.fail("checkpoint_every", "must be > 0, got " + format_number(*every));
    check_interval(o, "checkpoint_every", *every, sim);
    h.checkpoint_every =
        std::max<Index>(1, static_cast<Index>(std::ceil(*every / sim.dt() - 1e-9)));
    h.checkpoint_path =
        o.has("checkpoint") ? o.string("checkpoint") : checkpoint_path_for(spec.path);
    if (h.checkpoint_path.empty()) o.fail("checkpoint", "a file name expected, got ''");
    if (h.checkpoint_path == spec.path) o.fail("checkpoint", "must differ from the output file");
    // The run driver's cadence from now on, also when sim:output comes from a step callback
    // of the run under way.
    h.run->set_checkpoints(h.checkpoint_every, [&h](Simulation&) {
      write_checkpoint_file(h, h.checkpoint_path, capture(h.running_L, h));
    });
  } else if (o.has("checkpoint")) {
    o.fail("checkpoint", "names the file of checkpoint_every: give checkpoint_every too");
  }
}
}  // namespace

namespace {
// lpm run CASE restart=FILE: the checkpoint belongs to the simulation writing its output, and
// is restored at its sim:output.
void restore_from_restart(lua_State* L, SimHandle& h, const OutputSpec& spec) {
  ScriptContext& ctx = *context(L);
  if (ctx.restart_path.empty() || ctx.restart_used) return;
  if (h.sim->halo()) {  // under mpirun: the checkpoint's fields only for its own simulation
    Checkpoint meta;
    on_every_process([&] {
      const CheckpointRows none{0, 0};
      meta = read_checkpoint(ctx.restart_path, &none);
    });
    const auto it = meta.text.find("output.path");
    if (it == meta.text.end() || it->second != spec.path) return;
    restore_into(L, h, read_checkpoint_for(*h.sim, ctx.restart_path), ctx.restart_path);
    ctx.restart_used = true;
    return;
  }
  if (!ctx.restart) ctx.restart = std::make_shared<Checkpoint>(read_checkpoint(ctx.restart_path));
  const auto it = ctx.restart->text.find("output.path");
  if (it != ctx.restart->text.end() && it->second == spec.path) {
    restore_into(L, h, *ctx.restart, ctx.restart_path);
    ctx.restart_used = true;
    ctx.restart.reset();
  }
}
}  // namespace

int sim_output(lua_State* L) {
  enter_collective(L, "sim:output");
  SimHandle& h = check_sim(L);
  Simulation& sim = *h.sim;
  const Options o(L, 2,
                  {"file", "every", "fields", "series_every", "checkpoint_every", "checkpoint"});
  if (h.output)
    throw lpm::Error("this simulation writes its output to '" + h.output->spec().path +
                     "' already (one output file per simulation)");
  OutputSpec spec = read_output_spec(o, sim);
  read_checkpoint_options(o, h, spec);
  restore_from_restart(L, h, spec);
  // A simulation the script no longer references may still hold its output file (and its
  // lock) until Lua collects it: collect first, so that re-running into a file works.
  lua_gc(L, LUA_GCCOLLECT);
  // The checkpoint is this run's file from here on, claimed before the output file is
  // opened (output_paths.hpp), and kept only when the output opens too.
  h.checkpoint_claim = PathClaim();
  PathClaim checkpoint;
  if (h.checkpoint_every > 0)
    on_root([&] { checkpoint = claim_output_path(h.checkpoint_path, "checkpoint"); });
  if (h.resume) {  // a restored run: continue the checkpoint's file
    const std::string& saved = h.resume->text.at("output.path");
    if (saved != spec.path)
      throw lpm::Error("the restored checkpoint continues output '" + saved + "', not '" +
                       spec.path + "': give sim:output the checkpoint's file");
    if (h.resume->text.at("output.spec") != RunOutput::spec_text(spec))
      throw lpm::Error("sim:output asks for other samples than the checkpoint's (" +
                       h.resume->text.at("output.spec") + " against " + RunOutput::spec_text(spec) +
                       "): the series could not continue");
    h.output = std::make_unique<RunOutput>(std::move(spec), sim, *h.resume, h.restored_from,
                                           output_rows(sim));
    h.resume.reset();
    h.checkpoint_claim = std::move(checkpoint);
    return 0;
  }
  const ScriptContext& ctx = *context(L);
  const auto rows = output_rows(sim);
  // A path rank 0 cannot write fails on every process, before the collective create.
  if (rows) on_root([&] { OutputFile::check_writable(spec.path); });
  h.output = std::make_unique<RunOutput>(
      std::move(spec), sim, output_meta(sim, ctx.script_path, parameters_text(ctx)), rows);
  h.checkpoint_claim = std::move(checkpoint);
  return 0;
}

int sim_summary(lua_State* L) {
  enter_collective(L, "sim:summary");
  SimHandle& h = check_sim(L);
  check_table(L, 2);
  std::map<std::string, std::string> text;  // sorted, for a stable print-out
  std::map<std::string, double> numbers;
  lua_pushnil(L);
  while (lua_next(L, 2) != 0) {
    if (lua_type(L, -2) != LUA_TSTRING) {
      lua_pop(L, 2);
      throw ArgError(2, "keys must be strings");
    }
    const std::string key = lua_tostring(L, -2);
    const int t = lua_type(L, -1);
    if (t == LUA_TNUMBER) {
      numbers[key] = lua_tonumber(L, -1);
      text[key] = format_number(lua_tonumber(L, -1));
    } else if (t == LUA_TSTRING || t == LUA_TBOOLEAN) {
      text[key] =
          t == LUA_TSTRING ? lua_tostring(L, -1) : (lua_toboolean(L, -1) ? "true" : "false");
    } else {
      const std::string message =
          "value of '" + key + "': " + expected(L, -1, "number, string or boolean");
      lua_pop(L, 2);
      throw ArgError(2, message);
    }
    lua_pop(L, 1);
  }
  if (h.sim->halo()) {
    // Under mpirun the file's attributes are written collectively and must be the same on
    // every process, and rank 0 prints: rank 0's keys and values for all (a script may
    // compute a value per process, e.g. from os.clock or lpm.rank).
    std::string packed;
    char number[40];
    for (const auto& [key, value] : text) {
      const auto n = numbers.find(key);
      if (n != numbers.end()) std::snprintf(number, sizeof number, "%a", n->second);
      packed +=
          key + '\x1f' + (n != numbers.end() ? std::string("n") + number : "s" + value) + '\x1e';
    }
    packed = root_text(packed);
    text.clear();
    numbers.clear();
    for (std::size_t at = 0; at < packed.size();) {
      const std::size_t sep = packed.find('\x1f', at), end = packed.find('\x1e', sep);
      const std::string key = packed.substr(at, sep - at),
                        value = packed.substr(sep + 2, end - sep - 2);
      if (packed[sep + 1] == 'n') {
        numbers[key] = std::strtod(value.c_str(), nullptr);
        text[key] = format_number(numbers[key]);
      } else {
        text[key] = value;
      }
      at = end + 1;
    }
  }
  if (h.output) {  // collective under mpirun: every process writes the same attributes
    for (const auto& [key, value] : text) {
      if (numbers.count(key))
        h.output->file().write_summary(key, numbers[key]);
      else
        h.output->file().write_summary(key, value);
    }
  }
  if (!context(L)->quiet && !text.empty()) {
    std::printf("summary:\n");
    std::vector<std::string> missing;
    for (const auto& [key, value] : text) {
      std::printf("  %s = %s\n", key.c_str(), value.c_str());
      if (numbers.count(key) && std::isnan(numbers[key])) missing.push_back(key);
    }
    // Say why values are NaN: the run ended before the event they measure.
    if (!missing.empty()) {
      Simulation& sim = *h.sim;
      bool any_crack = false;
      for (int i = 0; i < sim.crack_tracker_count(); ++i)
        any_crack |= sim.crack_tracker(i).initiated();
      std::string keys;
      for (const auto& k : missing) keys += (keys.empty() ? "" : ", ") + k;
      std::printf("  (nan: %s %s not reached by t = %s s%s)\n", keys.c_str(),
                  missing.size() == 1 ? "was" : "were", format_number(sim.time()).c_str(),
                  sim.crack_tracker_count() > 0 && !any_crack
                      ? ": no crack tracker saw a fully damaged particle (D >= 0.95); a longer "
                        "t_end or a stronger load may get there"
                      : ": the event they measure did not happen in this run (see the case's "
                        "header)");
    }
    std::fflush(stdout);
  }
  return 0;
}

// ---- snapshots ---------------------------------------------------------------------------

int sim_snapshot(lua_State* L) {
  enter_collective(L, "sim:snapshot");
  SimHandle& h = check_sim(L);
  Simulation& sim = *h.sim;
  const Options o(L, 2, {"field", "file", "component", "range", "colormap", "slice_z", "title"});
  const std::string file = o.string("file");
  const std::string name = o.string("field");
  const int dim = sim.dim();
  if (field_width(name, dim) == 0) o.fail("field", unknown_name("field", name, field_names()));
  const std::string component = o.opt_string("component").value_or(default_component(name));
  const auto components = component_names(name, dim);
  if (name == "damage" && !component.empty()) o.fail("component", "damage has no components");
  if (name != "damage" &&
      std::find(components.begin(), components.end(), component) == components.end())
    o.fail("component", unknown_name("component of " + name, component, components));

  SnapshotData data;
  if (o.has("range")) {
    const auto r = o.numbers("range", {2});
    if (!(r[1] > r[0])) o.fail("range", "{min, max} with max > min expected");
    data.vmin = r[0];
    data.vmax = r[1];
  }
  const std::string cmap = o.opt_string("colormap").value_or("auto");
  if (cmap == "auto")
    data.colormap = ColorMap::Automatic;
  else if (cmap == "sequential")
    data.colormap = ColorMap::Sequential;
  else if (cmap == "diverging")
    data.colormap = ColorMap::Diverging;
  else
    o.fail("colormap", "'auto', 'sequential' or 'diverging' expected, got '" + cmap + "'");
  const auto slice_z = o.opt_number("slice_z");
  if (slice_z && dim == 2) o.fail("slice_z", "a 2D body has no slices");

  // The whole body's values and positions, gathered on rank 0 alone, which draws the
  // picture; every process returns its figures.
  const Lattice& lattice = sim.body().lattice();
  const Vec values = root_field(sim, part_scalar_field(sim, name, component), 1);
  const Vec X = root_field(sim, lattice.reference_position(), dim);
  data.dim = dim;
  data.spacing = sim.body().spacing();
  data.title = o.opt_string("title").value_or(component.empty() ? name : name + " " + component);
  data.time = sim.time();
  SnapshotInfo info{};
  on_root([&] {
    const Slice slice = dim == 2
                            ? Slice{X, values, 0.0}
                            : slice_nearest(X, lattice.spacing(), lattice.box(), values, slice_z);
    data.x = slice.x.data();
    data.n = slice.value.size();
    data.value = slice.value.data();
    info = write_png_snapshot(file, data);
  });
  if (const Halo* halo = sim.halo()) {
    double figures[4] = {double(info.width), double(info.height), info.vmin, info.vmax};
    if (!is_root()) figures[0] = figures[1] = figures[2] = figures[3] = 0.0;
    halo->sum(figures, 4);  // rank 0's values plus zeros: rank 0's, exactly
    info.width = static_cast<int>(figures[0]);
    info.height = static_cast<int>(figures[1]);
    info.vmin = figures[2];
    info.vmax = figures[3];
  }
  lua_createtable(L, 0, 5);
  set_string(L, "file", file);
  set_integer(L, "width", info.width);
  set_integer(L, "height", info.height);
  set_number(L, "vmin", info.vmin);
  set_number(L, "vmax", info.vmax);
  return 1;
}

}  // namespace lpm::scripting
