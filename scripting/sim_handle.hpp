// The simulation handle of the Lua API (lpm.Simulation) and what its bindings share: the
// run loop's state beside the engine's Simulation, and the small handles of crack trackers
// and reactions that refer back to it (tracker_bindings.cpp, reaction_bindings.cpp).
#pragma once
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "engine/dynamics/run.hpp"
#include "engine/io/checkpoint.hpp"
#include "engine/io/output_paths.hpp"
#include "engine/io/run_output.hpp"
#include "scripting/bindings.hpp"
#include "scripting/retired_outputs.hpp"

namespace lpm::scripting {

struct SimHandle {
  int body_id = 0;
  std::unique_ptr<Simulation> sim;
  // Under mpirun (scripting/distributed.hpp) sim holds this process's part, and no process
  // the whole body: its counts are kept here, from the body handle.
  Index bonds = 0;               // the whole body's
  std::vector<Index> set_sizes;  // the whole body's, per set id
  // Sets of the body when the simulation was made: the valid ones.
  int body_sets() const { return static_cast<int>(set_sizes.size()); }
  const Body& body() const { return sim->body(); }
  // The engine's run driver (engine/dynamics/run.hpp) steps it: sim:step and sim:run are its
  // advances, sim:on_step its callbacks (their functions held here), sim:stop its stop, the
  // run file its observer; running_L is the Lua thread of the advance under way.
  std::unique_ptr<Run> run;
  std::unique_ptr<RunObserver> output_observer;
  std::vector<std::unique_ptr<LuaRef>> step_callbacks;
  lua_State* running_L = nullptr;
  std::vector<ReactionProbe> reactions;
  std::unique_ptr<RunOutput> output;
  int id = 0;
  bool print_profile = false;  // lpm --profile: the phase times go to stderr when collected
  // Checkpoint and restart (docs/output.md).
  std::vector<std::pair<std::string, std::unique_ptr<LuaRef>>> persisted;  // sim:persist
  std::map<std::string, std::string> restored_tables;  // saved tables not persisted again yet
  std::unique_ptr<Checkpoint> resume;  // the output cursor sim:output continues from
  std::string expected_reactions;      // the restored run's reactions (checked at the start)
  std::string restored_from;
  Index checkpoint_every = 0;  // steps between checkpoints of sim:output{checkpoint_every}
  std::string checkpoint_path;
  PathClaim checkpoint_claim;  // checkpoint_path, this run's from sim:output on (rank 0's)
  ~SimHandle() {
    // Under mpirun the run file closes collectively: later, where every process is.
    if (output && sim && sim->halo()) retire_output(id, std::move(output));
    if (!print_profile || !sim) return;
    try {  // a destructor: nothing may escape
      std::fputs(sim->profile_report("simulation " + std::to_string(id)).c_str(), stderr);
    } catch (...) {
    }
  }
};

inline SimHandle& check_sim(lua_State* L, int arg = 1) {
  return check_handle<SimHandle>(L, arg, kSimulation);
}

inline std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

inline std::string unknown_name(const std::string& what, const std::string& name,
                         const std::vector<std::string>& valid) {
  std::string message = "unknown " + what + " '" + name + "' (expected " + join(valid) + ")";
  const std::string guess = closest_name(name, valid);
  if (!guess.empty())
    message = "unknown " + what + " '" + name + "' (did you mean '" + guess + "'?)";
  return message;
}

// ---- crack trackers and reactions: handles that refer back to their simulation ----------

struct ProbeRef {
  int index = 0;
};

inline void check_probe_name(const Options& o, const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    o.fail("name", "a non-empty name without '/' expected, got '" + name + "'");
}

inline void check_series_open(const SimHandle& h, const char* what) {
  if (h.output && h.output->started())
    throw lpm::Error(std::string("cannot add ") + what +
                     " now: the output series are already being written; add crack trackers "
                     "and reactions before the first step after sim:output");
}

inline void push_probe(lua_State* L, const char* metatable, int index) {
  auto* p = static_cast<ProbeRef*>(lua_newuserdatauv(L, sizeof(ProbeRef), 1));
  p->index = index;
  luaL_setmetatable(L, metatable);
  lua_pushvalue(L, 1);  // keeps the simulation alive
  lua_setiuservalue(L, -2, 1);
}

// The simulation and index of a tracker or reaction handle at arg 1.
inline std::pair<SimHandle*, int> check_probe(lua_State* L, const char* metatable) {
  const auto* p = static_cast<ProbeRef*>(check_userdata(L, 1, metatable));
  lua_getiuservalue(L, 1, 1);
  SimHandle& h = check_handle<SimHandle>(L, -1, kSimulation);
  lua_pop(L, 1);
  return {&h, p->index};
}

// What a run writes (output_bindings.cpp): the simulation's state with what the Lua layer
// keeps beside it (the output cursor, reactions, persisted tables), and its checkpoint file,
// written together under mpirun (collective); the run loop writes them at its cadence.
Checkpoint capture(lua_State* L, SimHandle& h);
std::string reactions_text(const SimHandle& h);  // the reactions, as a checkpoint records them
void write_checkpoint_file(const SimHandle& h, const std::string& path, const Checkpoint& c);
int sim_checkpoint(lua_State* L);
int sim_restore(lua_State* L);
int sim_persist(lua_State* L);
int sim_output(lua_State* L);
int sim_summary(lua_State* L);
int sim_snapshot(lua_State* L);

// Methods of lpm.Simulation defined beside their handles, and the handles' metatables.
int sim_crack_tracker(lua_State* L);
int sim_reaction(lua_State* L);
int sim_reaction_value(lua_State* L);
int sim_constraint_force(lua_State* L);
void register_tracker(lua_State* L);
void register_reaction(lua_State* L);

}  // namespace lpm::scripting
