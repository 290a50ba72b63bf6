// lpm.simulation{...} and its methods: the run loop with its callbacks, output and progress
// line, checkpoints; fields in and out; energies, snapshots and summaries. Crack trackers
// and reactions have files of their own (tracker_bindings.cpp, reaction_bindings.cpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "engine/core/parallel.hpp"
#include "engine/io/snapshot.hpp"
#include "scripting/distributed.hpp"
#include "scripting/fields.hpp"
#include "scripting/persist.hpp"
#include "scripting/progress.hpp"
#include "scripting/sim_handle.hpp"

namespace lpm::scripting {

namespace {

// ---- checkpoints ------------------------------------------------------------------------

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

// Under mpirun every process holds its own rows of the state (Simulation::state): they
// write the file together, in the serial layout. It is complete, or every process has the
// error, before any returns (collective). A path that is sim:output's checkpoint goes under
// its claim; any other is checked against the run's files.
void write_checkpoint_file(const SimHandle& h, const std::string& path, const Checkpoint& c) {
  CheckpointWriters writers;
  if (const auto rows = output_rows(*h.sim)) writers = {rows->comm, rows->root};
  write_checkpoint(path, c, writers, &h.checkpoint_claim);
}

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

int sim_checkpoint(lua_State* L) {
  enter_collective(L, "sim:checkpoint");
  SimHandle& h = check_sim(L);
  const std::string path = check_string(L, 2);
  if (path.empty()) throw ArgError(2, "a file name expected, got ''");
  if (h.busy)
    throw lpm::Error("sim:checkpoint cannot be called from a step callback: the step is not "
                     "complete there (use sim:output{checkpoint_every = ...})");
  write_checkpoint_file(h, path, capture(L, h));
  return 0;
}

int sim_restore(lua_State* L) {
  enter_collective(L, "sim:restore");
  SimHandle& h = check_sim(L);
  const std::string path = check_string(L, 2);
  if (h.busy) throw lpm::Error("sim:restore cannot be called from a step callback");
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

// ---- the run loop ------------------------------------------------------------------------

// Advances `steps` steps: straight to the next event (a step callback, a series row, a field
// frame), in chunks of about 0.1 s between looks at Ctrl-C and the progress line. Nothing
// runs per step that nobody asked for.
void advance(lua_State* L, SimHandle& h, Index steps, double t_end) {
  if (h.busy)
    throw lpm::Error(
        "the simulation is already running: sim:step and sim:run cannot be called "
        "from its own callbacks (use sim:stop() to end a run early)");
  struct BusyGuard {
    bool& flag;
    explicit BusyGuard(bool& f) : flag(f) { flag = true; }
    ~BusyGuard() { flag = false; }
  } busy(h.busy);
  Simulation& sim = *h.sim;
  // A small body steps on one thread unless a count was chosen (docs/threads.md); this
  // process's rows under mpirun.
  const StepThreads threads(sim.particles(), sim.dim());
  const Index first = sim.step_count(), last = first + steps;
  h.stop = false;
  Progress progress(context(L)->progress && steps > 1, whole_particles(sim), first, steps, t_end);
  while (!h.stop) {
    if (h.output && !h.output->started()) {
      if (!h.expected_reactions.empty() && h.expected_reactions != reactions_text(h))
        throw lpm::Error("the restored run declares other reactions than the checkpoint's (" +
                         h.expected_reactions + " against " + reactions_text(h) +
                         "): declare the same ones, before sim:run");
      h.output->start(sim, h.reactions);
    }
    if (sim.step_count() >= last) break;
    if (interrupt_pending()) {
      // Acknowledged here: the hook that would stop the next Lua instruction goes too.
      set_interrupt(false);
      lua_sethook(context(L)->main, nullptr, 0, 0);
      if (L != context(L)->main) lua_sethook(L, nullptr, 0, 0);
      throw lpm::Error("interrupted at step " + std::to_string(sim.step_count()) +
                       " (t = " + format_number(sim.time()) + " s)");
    }
    Index k = std::min(last - sim.step_count(), progress.chunk());
    for (const auto& hook : h.hooks) k = std::min(k, hook.every - sim.step_count() % hook.every);
    if (h.output) k = std::min(k, h.output->steps_to_next(sim));
    if (h.checkpoint_every > 0)
      k = std::min(k, h.checkpoint_every - sim.step_count() % h.checkpoint_every);
    if (k > 0 && context(L)->first_step_at < 0)
      context(L)->first_step_at =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - context(L)->started).count();
    sim.step(k);
    if (h.output) h.output->after_steps(sim, h.reactions);
    const Index now = sim.step_count();
    for (std::size_t i = 0; i < h.hooks.size() && !h.stop; ++i) {  // callbacks may add hooks
      if (now % h.hooks[i].every != 0) continue;
      ensure_stack(L, 3);
      h.hooks[i].fn->push(L);
      lua_pushvalue(L, 1);  // the simulation
      protected_call(L, 1, 0);
    }
    // After the row, frame and callbacks of this step: a run resumed here continues with
    // the next step, as the uninterrupted one does.
    if (h.checkpoint_every > 0 && now % h.checkpoint_every == 0)
      write_checkpoint_file(h, h.checkpoint_path, capture(L, h));
    progress.update(now, sim.time());
  }
  progress.finish();
  // The row at the end of the run, unless t_end lies behind the step this run started from
  // by a step or more (a restarted script replaying sim:run calls the checkpoint passed).
  const bool behind = steps == 0 && sim.time() - t_end >= sim.dt() * (1.0 - 1e-6);
  if (std::isfinite(t_end) && h.output && h.output->started() && !behind)
    h.output->final_row(sim, h.reactions);
}

int sim_step(lua_State* L) {
  enter_collective(L, "sim:step");
  SimHandle& h = check_sim(L);
  lua_Integer n = 1;
  if (!lua_isnoneornil(L, 2)) {
    n = check_integer(L, 2);
    if (n < 0) throw ArgError(2, "step count must be >= 0, got " + std::to_string(n));
    if (n > kMaxSteps - h.sim->step_count())
      throw ArgError(2, "step count " + std::to_string(n) + " from step " +
                            std::to_string(h.sim->step_count()) +
                            " goes past the most steps a run takes, 2^53 (docs/lua-api.md)");
  }
  advance(L, h, static_cast<Index>(n), NAN);
  return 0;
}

int sim_run(lua_State* L) {
  enter_collective(L, "sim:run");
  SimHandle& h = check_sim(L);
  const Options o(L, 2, {"t_end"});
  const double t_end = o.number("t_end");
  if (!std::isfinite(t_end)) o.fail("t_end", "must be finite");
  Index steps = 0;
  try {
    steps = h.sim->steps_until(t_end);
  } catch (const lpm::Error& e) {
    o.fail("t_end", e.what());
  }
  advance(L, h, steps, t_end);
  return 0;
}

int sim_stop(lua_State* L) {
  check_sim(L).stop = true;
  return 0;
}

int sim_on_step(lua_State* L) {
  SimHandle& h = check_sim(L);
  const lua_Integer every = check_integer(L, 2);
  if (every < 1) throw ArgError(2, "step interval must be >= 1, got " + std::to_string(every));
  check_function(L, 3);
  h.hooks.push_back(StepHook{static_cast<Index>(every), std::make_unique<LuaRef>(L, 3)});
  return 0;
}

// ---- fields ------------------------------------------------------------------------------

int sim_get(lua_State* L) {
  enter_collective(L, "sim:get");
  SimHandle& h = check_sim(L);
  Simulation& sim = *h.sim;
  const std::string name = check_string(L, 2);
  const int w = field_width(name, sim.dim());
  if (w == 0) throw ArgError(2, unknown_name("field", name, field_names()));
  const Vec values = field_values(sim, name);
  if (lua_isnoneornil(L, 3)) {
    push_array(L, values.data(), values.size());
    return 1;
  }
  const SetId set = check_set(L, 3, h.body_id, h.body_sets());
  const std::vector<Index> members = whole_set(sim.body().lattice(), sim.body().lattice().set(set));
  Vec picked(static_cast<Index>(members.size()) * w);
  for (std::size_t i = 0; i < members.size(); ++i)
    picked.segment(static_cast<Index>(i) * w, w) = values.segment(members[i] * w, w);
  push_array(L, picked.data(), picked.size());
  return 1;
}

int sim_set(lua_State* L) {
  enter_collective(L, "sim:set");
  SimHandle& h = check_sim(L);
  Simulation& sim = *h.sim;
  const std::string name = check_string(L, 2);
  static const std::vector<std::string> settable{"displacement", "velocity", "damage"};
  if (std::find(settable.begin(), settable.end(), name) == settable.end())
    throw ArgError(2, unknown_name("field to set", name, settable));
  const int dim = sim.dim();
  const int w = name == "damage" ? 1 : dim;
  Vec values;
  if (lua_type(L, 3) == LUA_TTABLE) {
    const Index n = whole_particles(sim);  // the whole body's, also under mpirun
    const auto v = read_numbers(L, 3, 3, name, static_cast<std::size_t>(n * w));
    values =
        part_field(sim, Eigen::Map<const Vec>(v.data(), n * w), w);  // this process's particles
  } else if (lua_type(L, 3) == LUA_TFUNCTION) {
    // At this process's particles (under mpirun its part's, ghosts included: the function
    // of the position gives their owners' values).
    const LuaRef fn(L, 3);
    const Vec& X = sim.body().lattice().reference_position();
    const Index n = sim.particles();
    values.resize(n * w);
    ensure_stack(L, dim + w + 3);
    on_every_process([&] {  // a failure on one process's particles is every process's
      for (Index p = 0; p < n; ++p) {
        lua_pushvalue(L, 3);
        for (int a = 0; a < dim; ++a) lua_pushnumber(L, X[p * dim + a]);
        protected_call(L, dim, w);
        for (int c = 0; c < w; ++c) {
          const int idx = -w + c;
          if (lua_type(L, idx) != LUA_TNUMBER) {
            const std::string got = type_name(L, idx);
            lua_pop(L, w);
            throw LuaCallbackError(fn.where() + ": the function given to sim:set('" + name +
                                   "') returned " + got + " as value " + std::to_string(c + 1) +
                                   " for particle " + std::to_string(whole_index(sim, p) + 1) +
                                   " (" + std::to_string(w) + " number" + (w > 1 ? "s" : "") +
                                   " expected)");
          }
          values[p * w + c] = lua_tonumber(L, idx);
        }
        lua_pop(L, w);
      }
    });
  } else {
    throw ArgError(3, expected(L, 3, "table or function"));
  }
  if (name == "displacement")
    sim.set_displacement(values);
  else if (name == "velocity")
    sim.set_velocity(values);
  else
    sim.set_damage(values.array());
  return 0;
}

// ---- results -----------------------------------------------------------------------------

// Energies of the whole body in J (2D: for the body's thickness) and, in 2D, the same per
// unit depth in J/m; the tracker figures G_f x length are J/m (docs/lua-api.md lists them).
int sim_energy(lua_State* L) {
  enter_collective(L, "sim:energy");
  Simulation& sim = *check_sim(L).sim;
  const Energies e = sim.energy();
  const double balance = e.dissipated_balance();
  const auto set = [L](const char* key, double value) {
    lua_pushnumber(L, value);
    lua_setfield(L, -2, key);
  };
  lua_createtable(L, 0, 13);
  set("kinetic", e.kinetic);
  set("strain", e.strain);
  set("external_work", e.external_work);
  set("dissipated_balance", balance);
  if (sim.dim() == 2) {
    const double depth = sim.body().thickness();
    set("depth", depth);
    set("kinetic_per_depth", e.kinetic / depth);
    set("strain_per_depth", e.strain / depth);
    set("external_work_per_depth", e.external_work / depth);
    set("dissipated_balance_per_depth", balance / depth);
  }
  const double eq12 = dissipated_energy(sim);
  set("dissipated_eq12", eq12);
  set("dissipated", eq12);  // the older name of dissipated_eq12
  set("dissipated_path", dissipated_energy(sim, TrackerLength::Path));
  return 1;
}

int sim_momentum(lua_State* L) {
  enter_collective(L, "sim:momentum");
  const Simulation& sim = *check_sim(L).sim;
  const auto p = sim.momentum();
  push_array(L, p.data(), sim.dim());
  return 1;
}

int sim_stable_dt(lua_State* L) {
  enter_collective(L, "sim:stable_dt");
  Simulation& sim = *check_sim(L).sim;
  lua_Integer iterations = 80;
  if (!lua_isnoneornil(L, 2)) {
    iterations = check_integer(L, 2);
    if (iterations < 2) throw ArgError(2, "at least 2 iterations expected");
  }
  lua_pushnumber(L, sim.stable_dt(static_cast<int>(iterations)));
  return 1;
}

int sim_phases(lua_State* L) {
  const auto names = check_sim(L).sim->phase_names();
  lua_createtable(L, static_cast<int>(names.size()), 0);
  for (std::size_t i = 0; i < names.size(); ++i) {
    lua_pushstring(L, names[i].c_str());
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// sim:profile(true | false) switches the per-phase timing on (clearing it) or off;
// sim:profile() returns {{phase=, seconds=, share=}, ...} in step order.
int sim_profile(lua_State* L) {
  Simulation& sim = *check_sim(L).sim;
  if (!lua_isnoneornil(L, 2)) {
    if (!lua_isboolean(L, 2)) throw ArgError(2, expected(L, 2, "boolean"));
    sim.enable_profiling(lua_toboolean(L, 2) != 0);
    return 0;
  }
  const auto prof = sim.profile();
  double total = 0.0;
  for (const auto& [name, sec] : prof) total += sec;
  lua_createtable(L, static_cast<int>(prof.size()), 0);
  for (std::size_t i = 0; i < prof.size(); ++i) {
    lua_createtable(L, 0, 3);
    lua_pushstring(L, prof[i].first.c_str());
    lua_setfield(L, -2, "phase");
    lua_pushnumber(L, prof[i].second);
    lua_setfield(L, -2, "seconds");
    lua_pushnumber(L, total > 0.0 ? prof[i].second / total : 0.0);
    lua_setfield(L, -2, "share");
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// ---- output ------------------------------------------------------------------------------

// "run.h5" -> "run.checkpoint.h5"
std::string checkpoint_path_for(const std::string& output) {
  const bool h5 = output.size() > 3 && output.compare(output.size() - 3, 3, ".h5") == 0;
  return (h5 ? output.substr(0, output.size() - 3) : output) + ".checkpoint.h5";
}

std::string parameters_text(const ScriptContext& ctx) {
  std::string s;
  for (const auto& [k, v] : ctx.params) s += (s.empty() ? "" : " ") + k + "=" + v;
  return s;
}

// An interval of sim:output [s] no run reaches the end of (more than kMaxSteps steps) is
// refused: its step count would not fit an Index.
void check_interval(const Options& o, const char* name, double seconds, const Simulation& sim) {
  if (seconds / sim.dt() > static_cast<double>(kMaxSteps))
    o.fail(name, format_short(seconds) + " s is " + format_short(seconds / sim.dt()) +
                     " steps of dt = " + format_short(sim.dt()) +
                     " s, more than a run takes (2^53 steps, docs/lua-api.md)");
}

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

// sim:output{checkpoint_every=, checkpoint=}: the step interval and file of the checkpoints.
void read_checkpoint_options(const Options& o, SimHandle& h, const OutputSpec& spec) {
  const Simulation& sim = *h.sim;
  if (auto every = o.opt_number("checkpoint_every")) {
    if (!(std::isfinite(*every) && *every > 0))
      o.fail("checkpoint_every", "must be > 0, got " + format_number(*every));
    check_interval(o, "checkpoint_every", *every, sim);
    h.checkpoint_every = std::max<Index>(1, static_cast<Index>(std::ceil(*every / sim.dt() - 1e-9)));
    h.checkpoint_path = o.has("checkpoint") ? o.string("checkpoint") : checkpoint_path_for(spec.path);
    if (h.checkpoint_path.empty()) o.fail("checkpoint", "a file name expected, got ''");
    if (h.checkpoint_path == spec.path) o.fail("checkpoint", "must differ from the output file");
  } else if (o.has("checkpoint")) {
    o.fail("checkpoint", "names the file of checkpoint_every: give checkpoint_every too");
  }
}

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

int sim_output(lua_State* L) {
  enter_collective(L, "sim:output");
  SimHandle& h = check_sim(L);
  Simulation& sim = *h.sim;
  const Options o(L, 2, {"file", "every", "fields", "series_every", "checkpoint_every", "checkpoint"});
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
                       h.resume->text.at("output.spec") + " against " +
                       RunOutput::spec_text(spec) + "): the series could not continue");
    h.output = std::make_unique<RunOutput>(std::move(spec), sim, *h.resume, h.restored_from);
    h.resume.reset();
    h.checkpoint_claim = std::move(checkpoint);
    return 0;
  }
  const ScriptContext& ctx = *context(L);
  h.output = std::make_unique<RunOutput>(std::move(spec), sim,
                                         output_meta(sim, ctx.script_path, parameters_text(ctx)));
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
      packed += key + '\x1f' + (n != numbers.end() ? std::string("n") + number : "s" + value) + '\x1e';
    }
    packed = root_text(packed);
    text.clear();
    numbers.clear();
    for (std::size_t at = 0; at < packed.size();) {
      const std::size_t sep = packed.find('\x1f', at), end = packed.find('\x1e', sep);
      const std::string key = packed.substr(at, sep - at), value = packed.substr(sep + 2, end - sep - 2);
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
      for (int i = 0; i < sim.crack_tracker_count(); ++i) any_crack |= sim.crack_tracker(i).initiated();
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
  lua_pushstring(L, file.c_str());
  lua_setfield(L, -2, "file");
  lua_pushinteger(L, info.width);
  lua_setfield(L, -2, "width");
  lua_pushinteger(L, info.height);
  lua_setfield(L, -2, "height");
  lua_pushnumber(L, info.vmin);
  lua_setfield(L, -2, "vmin");
  lua_pushnumber(L, info.vmax);
  lua_setfield(L, -2, "vmax");
  return 1;
}

// ---- properties --------------------------------------------------------------------------

int sim_index(lua_State* L) {
  SimHandle& h = check_sim(L);
  if (push_method(L)) return 1;  // a method, or nil for a non-string key
  const std::string key = lua_tostring(L, 2);
  const Simulation& sim = *h.sim;
  if (key == "time")
    lua_pushnumber(L, sim.time());
  else if (key == "dt")
    lua_pushnumber(L, sim.dt());
  else if (key == "step_count")
    lua_pushinteger(L, sim.step_count());
  else if (key == "particles")  // the whole body's, also under mpirun
    lua_pushinteger(L, whole_particles(sim));
  else if (key == "bonds")
    lua_pushinteger(L, static_cast<lua_Integer>(h.bonds));  // the whole body's
  else if (key == "dim")
    lua_pushinteger(L, sim.dim());
  else if (key == "threads")  // what its steps run on (docs/threads.md)
    lua_pushinteger(L, step_threads(sim.particles(), sim.dim()));
  else if (key == "model")
    lua_pushstring(L, to_string(sim.body().model()).c_str());
  else if (key == "spacing")
    lua_pushnumber(L, sim.body().spacing());
  else if (key == "thickness")
    lua_pushnumber(L, sim.body().thickness());
  else if (key == "dt_limit")
    lua_pushnumber(L, sim.dt_limit());
  else if (key == "damage_enabled")
    lua_pushboolean(L, sim.damage_enabled());
  else if (key == "lstar" && sim.damage_enabled())
    lua_pushnumber(L, sim.lstar());
  else if (key == "H_S" && sim.damage_enabled())
    lua_pushnumber(L, sim.H_S());
  else if (key == "H_S_diagonal" && sim.damage_enabled() && !std::isnan(sim.H_S_diagonal()))
    lua_pushnumber(L, sim.H_S_diagonal());
  else if (key == "regularization" && sim.damage_enabled())
    lua_pushstring(L, sim.regularization().c_str());
  else if (key == "tension_only_damage" && sim.damage_enabled())
    lua_pushboolean(L, sim.options().tension_only_damage);
  else if (key == "bond_law")
    lua_pushstring(L, sim.options().bond_law.c_str());
  else if (key == "damage_criterion" && sim.damage_enabled())
    lua_pushstring(L, sim.options().damage_criterion.c_str());
  else if (key == "output_file" && h.output)
    lua_pushstring(L, h.output->spec().path.c_str());
  else if (key == "restored_from" && !h.restored_from.empty())
    lua_pushstring(L, h.restored_from.c_str());
  else
    lua_pushnil(L);
  return 1;
}

int sim_newindex(lua_State* L) {
  check_sim(L);
  const std::string key = lua_type(L, 2) == LUA_TSTRING ? lua_tostring(L, 2) : type_name(L, 2);
  throw lpm::Error("cannot set sim." + key +
                   ": a simulation's fields are read-only (dt is chosen in lpm.simulation)");
}

int sim_tostring(lua_State* L) {
  SimHandle& h = check_sim(L);
  const Simulation& sim = *h.sim;
  const std::string s = std::string(kSimulation) + ": " + to_string(sim.body().model()) + ", " +
                        std::to_string(whole_particles(sim)) +
                        " particles, t = " + format_short(sim.time()) + " s, step " +
                        std::to_string(sim.step_count()) + ", dt = " + format_short(sim.dt()) +
                        " s" + (sim.damage_enabled() ? ", damage on" : ", damage off");
  lua_pushstring(L, s.c_str());
  return 1;
}

}  // namespace

SimulationRef check_simulation(lua_State* L, int arg, bool distributed) {
  SimHandle& h = check_sim(L, arg);
  // (The matrix form's users: operators and modes refuse a distributed simulation; the
  // static and quasi-static solves run distributed.)
  if (h.sim->halo() && !distributed)
    throw lpm::Error("the matrix form's operators and modes (sim:operator, sim:modes, sim:stiffness_check, "
                     "sim:export_operators) are not available under mpirun: run them on one process "
                     "(sim:solve_static and sim:solve_quasi_static are)");
  if (h.sim->options().bond_law != "eq3")
    throw lpm::Error(
        "the matrix form (operators, modes, static and quasi-static solves) is Eq. 3's: "
        "not available with bond_law = '" +
        h.sim->options().bond_law + "'");
  return SimulationRef{*h.sim, h.body_id, h.body(), h.set_sizes};
}

int lpm_simulation(lua_State* L) {
  enter_collective(L, "lpm.simulation");
  const Options o(L, 1,
                  {"body", "damage", "dt", "dt_safety", "stability_check_every", "lstar_factor",
                   "damage_at", "regularization", "lstar", "H_S", "tension_only_damage",
                   "allow_unstable_dt", "damage_criterion", "bond_law"});
  if (o.push("body") != LUA_TUSERDATA || !luaL_testudata(L, -1, kBody)) {
    const std::string message = expected(L, -1, "lpm.body");
    lua_pop(L, 1);
    o.fail("body", message);
  }
  BodyHandle& body = check_handle<BodyHandle>(L, -1, kBody);
  lua_pop(L, 1);  // the options table keeps it alive
  // Read here, checked by the engine (validate_options), reported against the field.
  SimulationOptions options;
  options.damage = o.opt_boolean("damage");
  options.dt = o.opt_number("dt");
  options.dt_safety = o.opt_number("dt_safety");
  options.lstar_factor = o.opt_number("lstar_factor");
  options.lstar = o.opt_number("lstar");
  options.H_S = o.opt_number("H_S");
  if (auto r = o.opt_string("regularization")) {
    try {
      options.regularization = regularization_from_string(*r);
    } catch (const lpm::Error& e) {
      o.fail("regularization", e.what());
    }
  }
  if (auto where = o.opt_string("damage_at")) {
    if (*where == "step_end") {
      options.damage_at = SimulationOptions::DamageAt::StepEnd;
    } else if (*where == "midpoint") {
      options.damage_at = SimulationOptions::DamageAt::Midpoint;
    } else {
      o.fail("damage_at", "'step_end' (the paper's Fig. 4) or 'midpoint' expected, got '" + *where + "'");
    }
  }
  if (auto t = o.opt_boolean("tension_only_damage")) options.tension_only_damage = *t;
  if (auto c = o.opt_string("damage_criterion")) options.damage_criterion = *c;
  if (auto b = o.opt_string("bond_law")) options.bond_law = *b;
  if (auto a = o.opt_boolean("allow_unstable_dt")) options.allow_unstable_dt = *a;
  if (auto c = o.opt_number("stability_check_every")) {
    if (!(std::isfinite(*c) && *c >= 1 && std::floor(*c) == *c))
      o.fail("stability_check_every", "a whole number of steps >= 1 expected");
    options.stability_check_every = static_cast<int>(std::min(*c, 1e9));
  }
  try {
    validate_options(options, body.body.material());
  } catch (const OptionError& e) {
    o.fail(e.option().c_str(), e.detail());
  }
  auto& holder = new_handle<SimHandle>(L, kSimulation);
  auto h = std::make_unique<SimHandle>();
  h->body_id = body.id;
  h->sim = make_simulation(body.body, options);
  h->bonds = body.bonds;
  h->set_sizes = body.set_sizes;
  h->id = ++context(L)->simulations;
  if (context(L)->profile) {
    h->print_profile = true;
    h->sim->enable_profiling(true);
  }
  ++body.simulations;
  holder = std::move(h);
  return 1;
}

void register_simulation(lua_State* L) {
  static const luaL_Reg methods[] = {
      {"step", guarded<sim_step>},
      {"run", guarded<sim_run>},
      {"stop", guarded<sim_stop>},
      {"on_step", guarded<sim_on_step>},
      {"get", guarded<sim_get>},
      {"set", guarded<sim_set>},
      {"energy", guarded<sim_energy>},
      {"momentum", guarded<sim_momentum>},
      {"stable_dt", guarded<sim_stable_dt>},
      {"phases", guarded<sim_phases>},
      {"profile", guarded<sim_profile>},
      {"crack_tracker", guarded<sim_crack_tracker>},
      {"reaction", guarded<sim_reaction>},
      {"reaction_value", guarded<sim_reaction_value>},
      {"constraint_force", guarded<sim_constraint_force>},
      {"output", guarded<sim_output>},
      {"summary", guarded<sim_summary>},
      {"snapshot", guarded<sim_snapshot>},
      {"checkpoint", guarded<sim_checkpoint>},
      {"restore", guarded<sim_restore>},
      {"persist", guarded<sim_persist>},
      {nullptr, nullptr},
  };
  new_metatable(L, kSimulation, methods, guarded<handle_gc<SimHandle>>, guarded<sim_tostring>,
                guarded<sim_index>);
  register_matrix(L);
  set_properties(L, kSimulation,
                 {"time",
                  "dt",
                  "step_count",
                  "particles",
                  "bonds",
                  "dim",
                  "threads",
                  "model",
                  "spacing",
                  "thickness",
                  "dt_limit",
                  "damage_enabled",
                  "lstar",
                  "H_S",
                  "H_S_diagonal",
                  "regularization",
                  "tension_only_damage",
                  "damage_criterion",
                  "bond_law",
                  "output_file",
                  "restored_from"});
  luaL_getmetatable(L, kSimulation);
  lua_pushcfunction(L, guarded<sim_newindex>);
  lua_setfield(L, -2, "__newindex");
  lua_pop(L, 1);

  register_tracker(L);
  register_reaction(L);
}

}  // namespace lpm::scripting
