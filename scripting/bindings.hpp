// The Lua case API (docs/lua-api.md): the `lpm` module and the userdata types it hands out.
// Internal to the scripting library; the Interpreter is the public entry point.
#pragma once
#include <initializer_list>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/model/body.hpp"
#include "engine/dynamics/simulation.hpp"
#include "scripting/lua_support.hpp"

namespace lpm::scripting {

// Metatable names (also the __name that messages show).
inline constexpr const char* kMaterial = "lpm.Material";
inline constexpr const char* kRandomField = "lpm.RandomField";
inline constexpr const char* kTimeFunction = "lpm.TimeFunction";
inline constexpr const char* kBody = "lpm.Body";
inline constexpr const char* kSet = "lpm.Set";
inline constexpr const char* kSimulation = "lpm.Simulation";
inline constexpr const char* kCrackTracker = "lpm.CrackTracker";
inline constexpr const char* kReaction = "lpm.Reaction";
inline constexpr const char* kVelocityBC = "lpm.VelocityBC";
inline constexpr const char* kOperator = "lpm.Operator";

// lpm.body{...}: mutable until a simulation is made from it.
struct BodyHandle {
  int id = 0;
  std::string lattice;  // "square" or "cubic"
  Body body;            // under mpirun this process's band (scripting/distributed.hpp)
  int simulations = 0;  // simulations made from it: the body is frozen once this is > 0
  // The whole body's counts, summed over the processes when they change (every process
  // makes the same edits), so that reading them needs no process but this one.
  Index particles = 0, bonds = 0;
  std::vector<Index> set_sizes;  // per set id
};

// body:point_set(pred). User value 1 holds the body's userdata (keeps it alive).
struct SetHandle {
  int body_id = 0;
  SetId id = 0;
};

// What body:velocity_bc and body:fix return: the body's velocity condition `index` (in
// declaration order), for sim:constraint_force and sim:reaction{velocity_bc=}.
struct VelocityBCHandle {
  int body_id = 0;
  int index = 0;
  int axis = 0;
  Index particles = 0;
};

// A native time function (lpm.ramp), callable from Lua too.
struct TimeFunctionHandle {
  TimeFunction function;
  std::string description;
};

// Registers every metatable and pushes the `lpm` table.
void push_lpm_module(lua_State* L);

// Per-type registration (called by push_lpm_module).
void register_material(lua_State* L);
void register_body(lua_State* L);
void register_simulation(lua_State* L);
// The matrix-form methods of lpm.Simulation and lpm.Operator (matrix_bindings.cpp), added by
// register_simulation to the simulation's method table.
void register_matrix(lua_State* L);

// The simulation at arg, for bindings outside simulation_bindings.cpp: the engine object, the
// identity of its body and the number of sets the body had when the simulation was made (the
// sets valid for it). Throws ArgError for anything else.
struct SimulationRef {
  Simulation& sim;
  int body_id;
  const Body& body;  // sim's own: under mpirun this process's part (sets of owned particles)
  // The whole body's set sizes, per set id: the sets made before the simulation (the valid ones).
  const std::vector<Index>& set_sizes;
};
// The matrix form's simulation argument. It refuses a distributed simulation unless
// `distributed` (the solves that have a distributed version).
SimulationRef check_simulation(lua_State* L, int arg, bool distributed = false);

// Constructors exposed in the lpm table.
int lpm_body(lua_State* L);
int lpm_simulation(lua_State* L);

// A material from an lpm.Material or a table of its fields at `index`; arg names the
// argument in messages ("field 'material': ..." when field is given).
Material material_at(lua_State* L, int index, int arg, const char* field = nullptr);
// A number, a function(t) -> number, or an lpm.TimeFunction at arg.
TimeFunction check_time_function(lua_State* L, int arg, const std::string& what);
// A predicate function(x, y[, z]) -> boolean at stack index `index`, called at once (it is
// only valid while that index holds the function).
std::function<bool(const double*)> stack_predicate(lua_State* L, int index, int dim);
// The body's set at arg, checked to belong to the body with this id.
SetId check_set(lua_State* L, int arg, int body_id, int set_limit = -1);

// A metatable with __name, __gc (when gc is given), __tostring and an __index holding the
// methods; methods are wrapped in the exception firewall by the caller.
void new_metatable(lua_State* L, const char* name, const luaL_Reg* methods, lua_CFunction gc,
                   lua_CFunction tostring, lua_CFunction index = nullptr);
// Records the names a handle's __index serves as properties (sim.time, tracker.jumps) in its
// metatable's __properties, for the console's Tab completion of `obj.` (methods: `obj:`).
void set_properties(lua_State* L, const char* name, std::initializer_list<const char*> names);

}  // namespace lpm::scripting
