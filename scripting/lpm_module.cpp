// The `lpm` table: materials, time functions, wave speeds, parameters and the constructors
// of bodies and simulations.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <type_traits>

#include "engine/core/parallel.hpp"
#include "engine/model/material.hpp"
#include "scripting/bindings.hpp"
#include "scripting/distributed.hpp"

namespace lpm::scripting {

void new_metatable(lua_State* L, const char* name, const luaL_Reg* methods, lua_CFunction gc,
                   lua_CFunction tostring, lua_CFunction index) {
  luaL_newmetatable(L, name);  // sets __name
  if (gc != nullptr) {
    lua_pushcfunction(L, gc);
    lua_setfield(L, -2, "__gc");
  }
  if (tostring != nullptr) {
    lua_pushcfunction(L, tostring);
    lua_setfield(L, -2, "__tostring");
  }
  lua_newtable(L);  // methods
  if (methods != nullptr) luaL_setfuncs(L, methods, 0);
  if (index != nullptr) {  // __index = index function with the methods as upvalue
    lua_pushcclosure(L, index, 1);
  }
  lua_setfield(L, -2, "__index");
  lua_pushliteral(L, "locked");  // getmetatable(obj) does not hand out the metatable
  lua_setfield(L, -2, "__metatable");
  lua_pop(L, 1);
}

void set_properties(lua_State* L, const char* name, std::initializer_list<const char*> names) {
  luaL_getmetatable(L, name);
  lua_createtable(L, 0, static_cast<int>(names.size()));
  for (const char* n : names) {
    lua_pushboolean(L, 1);
    lua_setfield(L, -2, n);
  }
  lua_setfield(L, -2, "__properties");
  lua_pop(L, 1);
}

// ---- materials ---------------------------------------------------------------------------

namespace {

static_assert(std::is_trivially_destructible_v<Material>, "a material userdata has no __gc");

// A number, or a random field (whose mean is then the value).
std::optional<double> number_or_field(const Options& o, const char* name,
                                      std::optional<RandomField>& field) {
  lua_State* L = o.lua();
  const int type = o.push(name);
  if (type == LUA_TUSERDATA) {
    void* p = luaL_testudata(L, -1, kRandomField);
    lua_pop(L, 1);
    if (!p) o.fail(name, "a number or an lpm.random_field expected");
    field = *static_cast<RandomField*>(p);
    return field->mean;
  }
  lua_pop(L, 1);
  return o.opt_number(name);
}

Material material_from_options(const Options& o) {
  Material m;
  auto positive = [&](const char* name, double v) {
    if (!(std::isfinite(v) && v > 0)) o.fail(name, "must be > 0, got " + format_number(v));
    return v;
  };
  m.E = positive("E", o.number("E"));
  m.nu = o.number("nu");
  if (!(m.nu > -1.0 && m.nu <= 0.5))
    o.fail("nu", "Poisson's ratio must lie in (-1, 0.5], got " + format_number(m.nu));
  m.rho = positive("rho", o.number("rho"));
  const auto strength = number_or_field(o, "strength", m.strength_field);
  const auto gf = number_or_field(o, "Gf", m.fracture_energy_field);
  if (strength.has_value() != gf.has_value())
    o.fail(strength ? "Gf" : "strength",
           "strength and Gf go together (both for a material that can break, neither for an "
           "elastic one)");
  if (strength) m.strength = positive("strength", *strength);
  if (gf) m.fracture_energy = positive("Gf", *gf);
  // Mohr-Coulomb's (damage_criterion = "mohr_coulomb"): checked against the strength below.
  if (const auto fc = o.opt_number("compressive_strength")) {
    if (!strength)
      o.fail("compressive_strength", "needs strength and Gf (a material that can break)");
    m.compressive_strength = positive("compressive_strength", *fc);
  }
  if (const auto phi = o.opt_number("friction_angle")) m.friction_angle = *phi;
  if (const auto gc = o.opt_number("Gc")) m.compressive_fracture_energy = positive("Gc", *gc);
  try {
    validate(m, Model::PlaneStress);  // the model's nu is checked by lpm.body
  } catch (const lpm::Error& e) {
    const std::string what = e.what();
    if (what.find("compressive_strength") != std::string::npos)
      o.fail("compressive_strength", what);
    if (what.find("friction_angle") != std::string::npos) o.fail("friction_angle", what);
    if (what.find("Gc") != std::string::npos) o.fail("Gc", what);
  }
  try {
    validate_wave_speed(m);
  } catch (const lpm::Error& e) {
    o.fail("rho", e.what());
  }
  return m;
}

std::string describe(const Material& m) {
  std::string s =
      "E=" + format_short(m.E) + ", nu=" + format_short(m.nu) + ", rho=" + format_short(m.rho);
  if (m.strength_field)
    s += ", strength=" + lpm::describe(*m.strength_field);
  else if (m.strength)
    s += ", strength=" + format_short(*m.strength);
  if (m.fracture_energy_field)
    s += ", Gf=" + lpm::describe(*m.fracture_energy_field);
  else if (m.fracture_energy)
    s += ", Gf=" + format_short(*m.fracture_energy);
  return s;
}

// ---- random fields -------------------------------------------------------------------------

int lpm_random_field(lua_State* L) {
  const Options o(L, 1,
                  {"correlation_length", "kernel", "mean", "cov", "marginal", "weibull_modulus",
                   "reference_volume", "seed"});
  RandomField f;
  f.mean = o.number("mean");
  f.correlation_length = o.opt_number("correlation_length").value_or(0.0);
  f.cov = o.opt_number("cov").value_or(0.0);
  f.weibull_modulus = o.opt_number("weibull_modulus").value_or(0.0);
  f.reference_volume = o.opt_number("reference_volume").value_or(0.0);
  const std::string kernel = o.opt_string("kernel").value_or("gaussian");
  if (kernel == "gaussian")
    f.kernel = RandomField::Kernel::Gaussian;
  else if (kernel == "exponential")
    f.kernel = RandomField::Kernel::Exponential;
  else
    o.fail("kernel", "'gaussian' or 'exponential' expected, got '" + kernel + "'");
  const std::string marginal = o.opt_string("marginal").value_or("normal");
  if (marginal == "normal")
    f.marginal = RandomField::Marginal::Normal;
  else if (marginal == "lognormal")
    f.marginal = RandomField::Marginal::Lognormal;
  else if (marginal == "weibull")
    f.marginal = RandomField::Marginal::Weibull;
  else
    o.fail("marginal", "'normal', 'lognormal' or 'weibull' expected, got '" + marginal + "'");
  const double seed = o.opt_number("seed").value_or(1.0);
  if (!(seed >= 0 && seed < 9007199254740992.0 && seed == std::floor(seed)))
    o.fail("seed", "an integer in [0, 2^53) expected, got " + format_number(seed));
  f.seed = static_cast<std::uint64_t>(seed);
  validate(f);
  auto* block = static_cast<RandomField*>(lua_newuserdatauv(L, sizeof(RandomField), 0));
  new (block) RandomField(f);  // trivially destructible: no __gc
  luaL_setmetatable(L, kRandomField);
  return 1;
}

int random_field_tostring(lua_State* L) {
  const RandomField& f = *static_cast<RandomField*>(check_userdata(L, 1, kRandomField));
  const std::string s = std::string(kRandomField) + "{" + lpm::describe(f) + "}";
  lua_pushstring(L, s.c_str());
  return 1;
}

int random_field_index(lua_State* L) {
  const RandomField& f = *static_cast<RandomField*>(check_userdata(L, 1, kRandomField));
  const std::string key = lua_type(L, 2) == LUA_TSTRING ? lua_tostring(L, 2) : "";
  if (key == "mean")
    lua_pushnumber(L, f.mean);
  else if (key == "cov")
    lua_pushnumber(L, f.marginal == RandomField::Marginal::Weibull && f.cov == 0
                          ? std::sqrt(std::tgamma(1 + 2 / weibull_modulus(f)) /
                                          std::pow(std::tgamma(1 + 1 / weibull_modulus(f)), 2) -
                                      1)
                          : f.cov);
  else if (key == "correlation_length")
    lua_pushnumber(L, f.correlation_length);
  else if (key == "kernel")
    lua_pushstring(L, to_string(f.kernel));
  else if (key == "marginal")
    lua_pushstring(L, to_string(f.marginal));
  else if (key == "weibull_modulus" && f.marginal == RandomField::Marginal::Weibull)
    lua_pushnumber(L, weibull_modulus(f));
  else if (key == "seed")
    lua_pushinteger(L, static_cast<lua_Integer>(f.seed));
  else
    lua_pushnil(L);
  return 1;
}

Material& push_material(lua_State* L, const Material& m) {
  auto* block = static_cast<Material*>(lua_newuserdatauv(L, sizeof(Material), 0));
  new (block) Material(m);  // trivially destructible: no __gc
  luaL_setmetatable(L, kMaterial);
  return *block;
}

int lpm_material(lua_State* L) {
  const Options o(
      L, 1, {"E", "nu", "rho", "strength", "Gf", "compressive_strength", "friction_angle", "Gc"});
  push_material(L, material_from_options(o));
  return 1;
}

int material_index(lua_State* L) {
  const Material& m = *static_cast<Material*>(check_userdata(L, 1, kMaterial));
  const std::string key = lua_type(L, 2) == LUA_TSTRING ? lua_tostring(L, 2) : "";
  if (key == "E")
    lua_pushnumber(L, m.E);
  else if (key == "nu")
    lua_pushnumber(L, m.nu);
  else if (key == "rho")
    lua_pushnumber(L, m.rho);
  else if (key == "strength" && m.strength)
    lua_pushnumber(L, *m.strength);
  else if (key == "Gf" && m.fracture_energy)
    lua_pushnumber(L, *m.fracture_energy);
  else if (key == "can_damage")
    lua_pushboolean(L, m.can_damage());
  else if (key == "compressive_strength" && m.compressive_strength)
    lua_pushnumber(L, *m.compressive_strength);
  else if (key == "friction_angle" && m.friction_angle)
    lua_pushnumber(L, *m.friction_angle);
  else if (key == "Gc" && m.compressive_fracture_energy)
    lua_pushnumber(L, *m.compressive_fracture_energy);
  else if (key == "varies_by_particle")
    lua_pushboolean(L, m.varies_by_particle());
  else
    lua_pushnil(L);
  return 1;
}

int material_tostring(lua_State* L) {
  const Material& m = *static_cast<Material*>(check_userdata(L, 1, kMaterial));
  const std::string s = std::string(kMaterial) + "{" + describe(m) + "}";
  lua_pushstring(L, s.c_str());
  return 1;
}

// ---- time functions ----------------------------------------------------------------------

int lpm_ramp(lua_State* L) {
  const double v0 = check_number(L, 1);
  const double t0 = check_number(L, 2);
  if (!std::isfinite(v0)) throw ArgError(1, "v0 must be finite");
  if (!(std::isfinite(t0) && t0 > 0)) throw ArgError(2, "t0 must be > 0, got " + format_number(t0));
  auto& holder = new_handle<TimeFunctionHandle>(L, kTimeFunction);
  holder = std::make_unique<TimeFunctionHandle>(TimeFunctionHandle{
      ramp(v0, t0), "lpm.ramp(" + format_number(v0) + ", " + format_number(t0) + ")"});
  return 1;
}

int time_function_call(lua_State* L) {
  auto& f = check_handle<TimeFunctionHandle>(L, 1, kTimeFunction);
  lua_pushnumber(L, f.function(check_number(L, 2)));
  return 1;
}

int time_function_tostring(lua_State* L) {
  auto& f = check_handle<TimeFunctionHandle>(L, 1, kTimeFunction);
  lua_pushstring(L, f.description.c_str());
  return 1;
}

// ---- wave speeds -------------------------------------------------------------------------

Model check_model(lua_State* L, int arg) {
  const std::string name = check_string(L, arg);
  try {
    return model_from_string(name);
  } catch (const lpm::Error& e) {
    throw ArgError(arg, e.what());
  }
}

int lpm_wave_speeds(lua_State* L) {
  Material m;
  Model model;
  if (luaL_testudata(L, 1, kBody) != nullptr) {
    const auto& b = check_handle<BodyHandle>(L, 1, kBody);
    m = b.body.material();
    model = b.body.model();
  } else {
    m = material_at(L, 1, 1);
    if (lua_isnoneornil(L, 2))
      throw ArgError(2, "model expected ('plane_stress', 'plane_strain' or '3d'), got no value");
    model = check_model(L, 2);
    validate(m, model);
  }
  const WaveSpeeds w = wave_speeds(m, model);
  lua_createtable(L, 0, 3);
  set_number(L, "longitudinal", w.longitudinal);
  set_number(L, "shear", w.shear);
  set_number(L, "rayleigh", w.rayleigh);
  return 1;
}

// ---- parameters --------------------------------------------------------------------------

int lpm_param(lua_State* L) {
  ScriptContext* ctx = context(L);
  const std::string name = check_string(L, 1);
  const int dtype = lua_type(L, 2);
  if (dtype != LUA_TNONE && dtype != LUA_TNIL && dtype != LUA_TNUMBER && dtype != LUA_TSTRING &&
      dtype != LUA_TBOOLEAN)
    throw ArgError(2, expected(L, 2, "number, string or boolean default"));
  ctx->params_read.insert(name);
  const std::string* given = nullptr;
  for (const auto& [key, value] : ctx->params)  // the last one given wins
    if (key == name) given = &value;
  if (given == nullptr) {
    lua_settop(L, 2);
    return 1;  // the default (nil without one)
  }
  const std::string& text = *given;
  switch (dtype) {
    case LUA_TSTRING:
      lua_pushstring(L, text.c_str());
      return 1;
    case LUA_TBOOLEAN: {
      if (text == "true" || text == "yes" || text == "on" || text == "1")
        lua_pushboolean(L, 1);
      else if (text == "false" || text == "no" || text == "off" || text == "0")
        lua_pushboolean(L, 0);
      else
        throw lpm::Error("parameter " + name + "=" + text +
                         ": true or false expected (the script's default is a boolean)");
      return 1;
    }
    default: {
      // Numbers are numbers; without a default, text that is not one stays a string.
      if (lua_stringtonumber(L, text.c_str()) != 0) {
        // 1e400 reads as inf (strtod's overflow), which "inf" itself does not: refused alike.
        if (lua_isinteger(L, -1) || std::isfinite(lua_tonumber(L, -1))) return 1;
        throw lpm::Error("parameter " + name + "=" + text + ": the number is too large for a " +
                         "double (it reads as " + format_number(lua_tonumber(L, -1)) +
                         "); a finite number expected");
      }
      if (dtype == LUA_TNUMBER)
        throw lpm::Error("parameter " + name + "=" + text +
                         ": a number expected (the script's default is " +
                         format_number(lua_tonumber(L, 2)) + ")");
      lua_pushstring(L, text.c_str());
      return 1;
    }
  }
}

}  // namespace

Material material_at(lua_State* L, int index, int arg, const char* field) {
  index = lua_absindex(L, index);
  const std::string prefix = field ? std::string("field '") + field + "': " : "";
  if (void* p = luaL_testudata(L, index, kMaterial)) return *static_cast<Material*>(p);
  if (lua_type(L, index) == LUA_TTABLE) {
    try {
      return material_from_options(Options(
          L, index,
          {"E", "nu", "rho", "strength", "Gf", "compressive_strength", "friction_angle", "Gc"}));
    } catch (const ArgError& e) {
      throw ArgError(arg, prefix + e.what());
    }
  }
  throw ArgError(arg, prefix + expected(L, index, "lpm.material"));
}

TimeFunction check_time_function(lua_State* L, int arg, const std::string& what) {
  switch (lua_type(L, arg)) {
    case LUA_TNUMBER: {
      const double v = lua_tonumber(L, arg);
      if (!std::isfinite(v)) throw ArgError(arg, "the value must be finite");
      return TimeFunction(v);
    }
    case LUA_TFUNCTION: {
      ScriptContext* ctx = context(L);
      auto fn = std::make_shared<LuaRef>(L, arg);
      const std::string label = (fn->where().empty() ? std::string("?") : fn->where()) +
                                ": the function given to " + what;
      // Sampled once per step per condition by the engine, on the thread stepping it.
      return TimeFunction(std::function<double(double)>([ctx, fn, label](double t) {
        lua_State* T = ctx->current ? ctx->current : ctx->main;
        ensure_stack(T, 3);
        fn->push(T);
        lua_pushnumber(T, t);
        protected_call(T, 1, 1);
        int ok = 0;
        const double v = lua_tonumberx(T, -1, &ok);
        const bool number = ok && lua_type(T, -1) == LUA_TNUMBER;
        const std::string got = number ? "" : type_name(T, -1);
        lua_pop(T, 1);
        if (!number)
          throw LuaCallbackError(label + " returned " + got + " at t = " + format_number(t) +
                                 " s (a number expected)");
        if (!std::isfinite(v))
          throw LuaCallbackError(label + " returned " + format_number(v) +
                                 " at t = " + format_number(t) + " s (a finite number expected)");
        return v;
      }));
    }
    case LUA_TUSERDATA:
      if (luaL_testudata(L, arg, kTimeFunction))
        return check_handle<TimeFunctionHandle>(L, arg, kTimeFunction).function;
      [[fallthrough]];
    default:
      throw ArgError(arg, expected(L, arg, "number or function"));
  }
}

std::function<bool(const double*)> stack_predicate(lua_State* L, int index, int dim) {
  index = lua_absindex(L, index);
  auto warned = std::make_shared<bool>(false);
  return [L, index, dim, warned](const double* x) {
    ensure_stack(L, dim + 3);
    lua_pushvalue(L, index);
    for (int a = 0; a < dim; ++a) lua_pushnumber(L, x[a]);
    protected_call(L, dim, 1);
    const int type = lua_type(L, -1);
    const bool result = lua_toboolean(L, -1);
    // Lua counts every value but nil and false as true, 0 included: a predicate returning
    // 0 / 1 selects every particle. Say so once per predicate.
    if (type != LUA_TBOOLEAN && type != LUA_TNIL && !*warned) {
      *warned = true;
      const std::string value = type == LUA_TNUMBER ? format_number(lua_tonumber(L, -1))
                                                    : std::string(luaL_typename(L, -1));
      lua_Debug ar;
      std::string where;
      lua_pushvalue(L, index);
      if (lua_getinfo(L, ">S", &ar) && ar.linedefined > 0)
        where = std::string(ar.short_src) + ":" + std::to_string(ar.linedefined) + ": ";
      std::fprintf(stderr,
                   "lpm: warning: %sthe predicate returned %s, not a boolean; Lua counts every "
                   "value but nil and false as true (0 included), so it selects that particle. "
                   "Return a comparison, e.g. x < 0.01\n",
                   where.c_str(), value.c_str());
    }
    lua_pop(L, 1);
    return result;
  };
}

void register_material(lua_State* L) {
  new_metatable(L, kRandomField, nullptr, nullptr, guarded<random_field_tostring>, nullptr);
  luaL_getmetatable(L, kRandomField);
  lua_pushcfunction(L, guarded<random_field_index>);
  lua_setfield(L, -2, "__index");
  lua_pop(L, 1);
  new_metatable(L, kMaterial, nullptr, nullptr, guarded<material_tostring>, nullptr);
  luaL_getmetatable(L, kMaterial);
  lua_pushcfunction(L, guarded<material_index>);
  lua_setfield(L, -2, "__index");
  lua_pop(L, 1);

  new_metatable(L, kTimeFunction, nullptr, guarded<handle_gc<TimeFunctionHandle>>,
                guarded<time_function_tostring>);
  luaL_getmetatable(L, kTimeFunction);
  lua_pushcfunction(L, guarded<time_function_call>);
  lua_setfield(L, -2, "__call");
  lua_pop(L, 1);
}

void push_lpm_module(lua_State* L) {
  register_material(L);
  register_body(L);
  register_simulation(L);
  static const luaL_Reg functions[] = {
      {"material", guarded<lpm_material>}, {"random_field", guarded<lpm_random_field>},
      {"body", guarded<lpm_body>},         {"simulation", guarded<lpm_simulation>},
      {"ramp", guarded<lpm_ramp>},         {"wave_speeds", guarded<lpm_wave_speeds>},
      {"param", guarded<lpm_param>},       {nullptr, nullptr},
  };
  luaL_newlib(L, functions);
  lua_pushstring(L, LPM_VERSION);
  lua_setfield(L, -2, "version");
  lua_pushboolean(L, context(L)->console);
  lua_setfield(L, -2, "console");
  lua_pushinteger(L, available_threads());
  lua_setfield(L, -2, "threads");
  // Under mpirun (a distributed build): this process's rank, from 0, and the number of
  // processes; 0 and 1 otherwise. Every process runs the script; rank 0 prints.
  lua_pushinteger(L, process_rank());
  lua_setfield(L, -2, "rank");
  lua_pushinteger(L, process_count());
  lua_setfield(L, -2, "processes");
}

}  // namespace lpm::scripting
