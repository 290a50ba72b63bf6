// sim:reaction{...}, sim:reaction_value, sim:constraint_force and the reaction handle.
#include <cmath>

#include "scripting/distributed.hpp"
#include "scripting/sim_handle.hpp"

namespace lpm::scripting {

namespace {

int velocity_bc_at(lua_State* L, int index, const SimHandle& h) {
  const auto* bc = static_cast<VelocityBCHandle*>(luaL_testudata(L, index, kVelocityBC));
  if (bc == nullptr) return -1;
  if (bc->body_id != h.body_id) return -2;
  return bc->index;
}




int reaction_value(lua_State* L) {
  enter_collective(L, "reaction:value");
  auto [h, id] = check_probe(L, kReaction);
  lua_pushnumber(L, h->reactions.at(id).value(*h->sim));
  return 1;
}

int reaction_index(lua_State* L) {
  auto [h, id] = check_probe(L, kReaction);
  const ReactionProbe& r = h->reactions.at(id);
  const std::string key = lua_type(L, 2) == LUA_TSTRING ? lua_tostring(L, 2) : "";
  if (key == "value")
    lua_pushcfunction(L, guarded<reaction_value>);
  else if (key == "name")
    lua_pushstring(L, r.name.c_str());
  else if (key == "axis" && r.velocity_bc < 0)
    lua_pushlstring(L, &"xyz"[r.axis], 1);
  else
    lua_pushnil(L);
  return 1;
}

int reaction_tostring(lua_State* L) {
  auto [h, id] = check_probe(L, kReaction);
  const ReactionProbe& r = h->reactions.at(id);
  const std::string s = std::string(kReaction) + " '" + r.name + "': " +
                        (r.velocity_bc >= 0 ? "constraint force of velocity condition #" +
                                                  std::to_string(r.velocity_bc + 1)
                                            : std::string("stress sum along ") + "xyz"[r.axis]);
  lua_pushstring(L, s.c_str());
  return 1;
}

}  // namespace

int sim_reaction(lua_State* L) {
  SimHandle& h = check_sim(L);
  const Options o(L, 2, {"name", "set", "axis", "velocity_bc"});
  const std::string name = o.string("name");
  check_probe_name(o, name);
  for (const auto& r : h.reactions)
    if (r.name == name) o.fail("name", "a reaction '" + name + "' exists already");
  ReactionProbe probe{name, 0, 0, -1};
  if (o.has("velocity_bc")) {
    if (o.has("set") || o.has("axis"))
      o.fail("velocity_bc", "give either velocity_bc or set and axis, not both");
    o.push("velocity_bc");
    const int index = velocity_bc_at(L, -1, h);
    const std::string message = expected(L, -1, kVelocityBC);
    lua_pop(L, 1);
    if (index == -1) o.fail("velocity_bc", message);
    if (index == -2) o.fail("velocity_bc", "the condition belongs to another body");
    probe.velocity_bc = index;
  } else {
    if (o.push("set") != LUA_TUSERDATA || !luaL_testudata(L, -1, kSet)) {
      const std::string message = expected(L, -1, "lpm.Set");
      lua_pop(L, 1);
      o.fail("set", message);
    }
    const auto* s = static_cast<SetHandle*>(lua_touserdata(L, -1));
    lua_pop(L, 1);
    if (s->body_id != h.body_id || s->id >= h.body_sets())
      o.fail("set", "the set belongs to another body");
    probe.set = s->id;
    probe.axis = o.axis("axis", h.sim->dim());
  }
  check_series_open(h, "a reaction");
  h.reactions.push_back(probe);
  push_probe(L, kReaction, static_cast<int>(h.reactions.size() - 1));
  return 1;
}

int sim_reaction_value(lua_State* L) {
  enter_collective(L, "sim:reaction_value");
  SimHandle& h = check_sim(L);
  const std::string name = check_string(L, 2);
  std::vector<std::string> names;
  for (const auto& r : h.reactions) {
    if (r.name == name) {
      lua_pushnumber(L, r.value(*h.sim));
      return 1;
    }
    names.push_back(r.name);
  }
  throw ArgError(2, names.empty() ? "no reaction '" + name + "' (sim:reaction declares one)"
                                  : unknown_name("reaction", name, names));
}

int sim_constraint_force(lua_State* L) {
  enter_collective(L, "sim:constraint_force");
  SimHandle& h = check_sim(L);
  const int index = velocity_bc_at(L, 2, h);
  if (index == -1) throw ArgError(2, expected(L, 2, kVelocityBC));
  if (index == -2) throw ArgError(2, "the condition belongs to another body");
  lua_pushnumber(L, h.sim->constraint_force(index));
  return 1;
}

void register_reaction(lua_State* L) {
  new_metatable(L, kReaction, nullptr, nullptr, guarded<reaction_tostring>);
  luaL_getmetatable(L, kReaction);
  lua_pushcfunction(L, guarded<reaction_index>);
  lua_setfield(L, -2, "__index");
  lua_pop(L, 1);
}

}  // namespace lpm::scripting
