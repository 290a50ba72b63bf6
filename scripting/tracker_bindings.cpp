// sim:crack_tracker{...} and the crack-tracker handle (lpm.CrackTracker): tip, lengths, speeds.
#include <cmath>

#include "scripting/distributed.hpp"
#include "scripting/sim_handle.hpp"

namespace lpm::scripting {

namespace {

const CrackTracker& check_tracker(lua_State* L, int* dim = nullptr) {
  auto [h, id] = check_probe(L, kCrackTracker);
  if (dim) *dim = h->sim->dim();
  return h->sim->crack_tracker(id);
}

int tracker_tip(lua_State* L) {
  int dim = 2;
  const CrackTracker& t = check_tracker(L, &dim);
  push_array(L, t.tip().data(), dim);
  return 1;
}

int tracker_length(lua_State* L) {
  lua_pushnumber(L, check_tracker(L).length());
  return 1;
}

int tracker_path_length(lua_State* L) {
  lua_pushnumber(L, check_tracker(L).path_length());
  return 1;
}

int tracker_speed(lua_State* L) {
  lua_pushnumber(L, check_tracker(L).speed());
  return 1;
}

int tracker_max_speed(lua_State* L) {
  lua_pushnumber(L, check_tracker(L).max_speed());
  return 1;
}

int tracker_distance(lua_State* L) {
  lua_pushnumber(L, check_tracker(L).distance());
  return 1;
}

int tracker_initiated(lua_State* L) {
  lua_pushboolean(L, check_tracker(L).initiated());
  return 1;
}

int tracker_initiation_time(lua_State* L) {
  const CrackTracker& t = check_tracker(L);
  if (t.initiated())
    lua_pushnumber(L, t.initiation_time());
  else
    lua_pushnil(L);
  return 1;
}

int tracker_index(lua_State* L) {
  const CrackTracker& t = check_tracker(L);
  if (push_method(L)) return 1;  // a method, or nil for a non-string key
  const std::string key = lua_tostring(L, 2);
  if (key == "name")
    lua_pushstring(L, t.name().c_str());
  else if (key == "path_spacing")
    lua_pushnumber(L, t.path_spacing());
  else if (key == "speed_window")
    lua_pushnumber(L, t.speed_window());
  else if (key == "jumps")
    lua_pushinteger(L, t.jumps());
  else
    lua_pushnil(L);
  return 1;
}

int tracker_tostring(lua_State* L) {
  auto [h, id] = check_probe(L, kCrackTracker);
  const CrackTracker& t = h->sim->crack_tracker(id);
  std::string s = std::string(kCrackTracker) + " '" + t.name() + "': ";
  if (!t.initiated()) {
    s += "not initiated";
  } else {
    s += "tip (" + format_short(t.tip()[0]) + ", " + format_short(t.tip()[1]);
    if (h->sim->dim() == 3) s += ", " + format_short(t.tip()[2]);
    s += "), length " + format_short(t.length()) + " m, path length " +
         format_short(t.path_length()) + " m";
  }
  lua_pushstring(L, s.c_str());
  return 1;
}

// A velocity condition handle of the simulation's body at stack index `index`, or -1.

}  // namespace

int sim_crack_tracker(lua_State* L) {
  enter_collective(L, "sim:crack_tracker");
  SimHandle& h = check_sim(L);
  Simulation& sim = *h.sim;
  const Options o(L, 2, {"name", "origin", "region", "path_spacing", "speed_window", "in_plane"});
  const std::string name = o.string("name");
  check_probe_name(o, name);
  for (int k = 0; k < sim.crack_tracker_count(); ++k)
    if (sim.crack_tracker(k).name() == name)
      o.fail("name", "a crack tracker '" + name + "' exists already");
  const int dim = sim.dim();
  const auto origin = o.numbers("origin", {static_cast<std::size_t>(dim)});
  const auto spacing = o.opt_number("path_spacing");
  if (spacing && !(std::isfinite(*spacing) && *spacing >= 0))
    o.fail("path_spacing", "must be >= 0, got " + format_number(*spacing));
  const auto window = o.opt_number("speed_window");
  if (window && !(std::isfinite(*window) && *window >= sim.dt()))
    o.fail("speed_window", "must be at least one time step (" + format_number(sim.dt()) +
                               " s), got " + format_number(*window));
  if (window && *window > kMaxWindowSteps * sim.dt())
    o.fail("speed_window", "spans more than 100000 time steps: " + format_number(*window) + " s");
  check_series_open(h, "a crack tracker");
  SetId region = 0;
  const int type = o.push("region");
  if (type == LUA_TFUNCTION) {
    try {
      on_every_process([&] { region = sim.add_set(stack_predicate(L, -1, dim)); });  // on the part
    } catch (...) {
      lua_pop(L, 1);
      throw;
    }
  } else if (type == LUA_TUSERDATA && luaL_testudata(L, -1, kSet)) {
    const auto* s = static_cast<SetHandle*>(lua_touserdata(L, -1));
    if (s->body_id != h.body_id || s->id >= h.body_sets()) {
      lua_pop(L, 1);
      o.fail("region", "the set belongs to another body");
    }
    region = s->id;
  } else {
    const std::string message = expected(L, -1, "function or lpm.Set");
    lua_pop(L, 1);
    o.fail("region", message);
  }
  lua_pop(L, 1);
  // Under mpirun each process holds the region's owned members: count them all.
  double members = static_cast<double>(sim.body().lattice().set(region).size());
  if (sim.halo()) members = sim.halo()->sum(members);
  if (members == 0) o.fail("region", "the region holds no particle");
  std::array<double, 3> o3{0, 0, 0};
  for (int a = 0; a < dim; ++a) o3[a] = origin[a];
  int id = 0;
  try {
    id = sim.add_crack_tracker(name, o3, region, spacing, window,
                               o.opt_boolean("in_plane").value_or(false));
  } catch (const OptionError& e) {
    o.fail(e.option().c_str(), e.detail());
  }
  push_probe(L, kCrackTracker, id);
  return 1;
}

void register_tracker(lua_State* L) {
  static const luaL_Reg tracker_methods[] = {
      {"tip", guarded<tracker_tip>},
      {"length", guarded<tracker_length>},
      {"path_length", guarded<tracker_path_length>},
      {"speed", guarded<tracker_speed>},
      {"max_speed", guarded<tracker_max_speed>},
      {"distance", guarded<tracker_distance>},
      {"initiated", guarded<tracker_initiated>},
      {"initiation_time", guarded<tracker_initiation_time>},
      {nullptr, nullptr},
  };
  new_metatable(L, kCrackTracker, tracker_methods, nullptr, guarded<tracker_tostring>,
                guarded<tracker_index>);
  set_properties(L, kCrackTracker, {"name", "path_spacing", "speed_window", "jumps"});
}

}  // namespace lpm::scripting
