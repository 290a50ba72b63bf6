// Errors read the Lua way: a script error names file:line with a traceback, an engine error
// names the script line of the call, a callback error stops the run and names its line, and
// each bad argument is reported as "bad argument #n to 'f' (...)".
#include <filesystem>

#include "support.hpp"

using lpm::scripting::Interpreter;
using namespace lpm::test;

TEST_CASE("a script error names file:line and carries a traceback") {
  TempDir dir;
  const std::string path = dir / "broken.lua";
  write_file(path,
             "local x = 1\n"
             "local function f(t)\n"
             "  return t.missing.field\n"  // line 3
             "end\n"
             "f({})\n");
  Interpreter lua;
  std::string error;
  CHECK_FALSE(lua.run_file(path, &error));
  CHECK(error.rfind(path + ":3: attempt to index a nil value (field 'missing')", 0) == 0);
  CHECK(contains(error, "stack traceback:"));
  CHECK(contains(error, path + ":5: in main chunk"));

  write_file(path, "x = = 1\n");  // a syntax error
  CHECK_FALSE(lua.run_file(path, &error));
  CHECK(error.rfind(path + ":1:", 0) == 0);
}

TEST_CASE("errors name the whole script path, however long (Lua shortens chunk names to 60)") {
  TempDir dir;
  std::filesystem::path deep = dir.path();
  for (int i = 0; i < 4; ++i) deep /= "a-directory-name-long-enough-to-pass-lua-idsize";
  std::filesystem::create_directories(deep);
  const std::string path = (deep / "broken.lua").string();
  REQUIRE(path.size() > 120);
  write_file(path, "local m = lpm.material{E = -1, nu = 0.2, rho = 1}\n");  // an engine error
  Interpreter lua;
  std::string error;
  CHECK_FALSE(lua.run_file(path, &error));
  CHECK(error.rfind(path + ":1: ", 0) == 0);
  CHECK(contains(error, path + ":1: in main chunk"));
  CHECK_FALSE(contains(error, "..."));
}

TEST_CASE("an engine error names the script line of the call") {
  Interpreter lua;
  // l* = Dp = 1 mm >= 2 Gf E / sigma_U^2 = 7e-9 m: the damage law refuses (Eq. 10).
  std::string error = run_error(lua, std::string(kSmallBody) +
                                         "bad = lpm.material{E = 32e9, nu = 0.2, rho = 2450,"
                                         " strength = 3e6, Gf = 1e-6}\n"
                                         "b2 = lpm.body{spacing = 1e-3, box = {0, 0, 0.01, 0.01},"
                                         " material = bad}\n"
                                         "sim = lpm.simulation{body = b2}\n");
  CHECK(error.rfind("test:7: ", 0) == 0);  // kSmallBody is lines 1-4
  CHECK(contains(error, "[C]: in function 'lpm.simulation'"));
  // A blow-up in sim:run names the sim:run line (elastic: with damage on, the bonds break
  // before |v| exceeds c, and the blow-up check does not see it).
  error = run_error(lua, std::string(kSmallBody) +
                             "sim = lpm.simulation{body = body, dt = 1e-5, damage = false,\n"
                             "                     allow_unstable_dt = true}\n"
                             "sim:set('velocity', function(x, y) return 0, x end)\n"
                             "sim:run{t_end = 1e-3}\n");
  CHECK(error.rfind("test:8: numerical instability", 0) == 0);
  CHECK(contains(error, "in method 'run'"));
  CHECK(contains(error, "dt is above the stable limit"));
  // Without allow_unstable_dt that step is refused where it is given, naming both numbers.
  error = run_error(lua, std::string(kSmallBody) + "sim = lpm.simulation{body = body, dt = 1e-5}\n");
  CHECK(error.rfind("test:5: dt = 1e-05 s exceeds the stable limit", 0) == 0);
  CHECK(contains(error, "times the limit 2/omega_max = "));
  // A stable step with an absurd initial velocity: the message blames the loading, not dt.
  error = run_error(lua, std::string(kSmallBody) +
                             "sim = lpm.simulation{body = body, damage = false}\n"
                             "sim:set('velocity', function(x, y) return 0, 1e9 * x end)\n"
                             "sim:run{t_end = 1e-4}\n");
  CHECK(contains(error, "numerical instability"));
  CHECK(contains(error, "dt is stable, so the likely cause is a loading"));
}

TEST_CASE("an error in a callback stops the run cleanly and names the callback's line") {
  Interpreter lua;
  run_ok(lua, std::string(kSmallBody) + "sim = lpm.simulation{body = body}");
  std::string error = run_error(lua,
                                "sim:on_step(1, function(s)\n"
                                "  if s.step_count == 7 then error('stop here') end\n"
                                "end)\n"
                                "sim:run{t_end = 1}\n");
  CHECK(error.rfind("test:2: stop here", 0) == 0);
  CHECK(contains(error, "in method 'run'"));
  CHECK(contains(error, "test:4: in main chunk"));
  CHECK(eval(lua, "sim.step_count") == 7);  // the state of the last completed step
  // The simulation stays usable.
  Interpreter fresh;
  run_ok(fresh, std::string(kSmallBody) +
                    "s = body:point_set(function(x, y) return x < 1e-3 end)\n"
                    "body:velocity_bc(s, 'x', function(t)\n"
                    "  if t > 3e-7 then return nil end return 1\n"
                    "end)\n"
                    "sim = lpm.simulation{body = body}\n");
  error = run_error(fresh, "sim:step(10)");
  // Named by the line that defines the function (after kSmallBody's 4 lines and one more).
  CHECK(contains(error, "test:6: the function given to velocity_bc returned nil"));
  CHECK(eval(fresh, "sim.step_count") == 1);
  // A predicate's error names the predicate.
  error = run_error(fresh, std::string(kSmallBody) +
                               "body:point_set(function(x, y)\n"
                               "  return x < nil\n"
                               "end)\n");
  CHECK(error.rfind("test:6: attempt to compare", 0) == 0);
}

TEST_CASE("each bad argument gives an error that names it") {
  struct Case {
    const char* code;
    const char* message;
  };
  const Case cases[] = {
      {"lpm.material{E = 1, nu = 0.2}",
       "bad argument #1 to 'material' (field 'rho': number expected, got nil)"},
      {"lpm.material{E = -1, nu = 0.2, rho = 1}", "(field 'E': must be > 0, got -1)"},
      {"lpm.material{E = 1, nu = 0.7, rho = 1}", "(field 'nu': Poisson's ratio must lie in"},
      {"lpm.material{E = 1, nu = 0.2, rho = 1, strength = 1}", "strength and Gf go together"},
      {"lpm.material{E = 1, nu = 0.2, rho = 1, Gff = 2}",
       "bad argument #1 to 'material' (unknown field 'Gff' (did you mean 'Gf'?))"},
      {"lpm.material(5)", "bad argument #1 to 'material' (table expected, got number)"},
      {"lpm.body{spacing = 1e-3, box = {0, 0, 1}, material = mat}",
       "bad argument #1 to 'body' (field 'box': 4 numbers expected, got 3)"},
      {"lpm.body{spacing = 1e-3, box = {0, 0, 'a', 1}, material = mat}",
       "(field 'box': entry 3: number expected, got string)"},
      {"lpm.body{lattice = 'hex', spacing = 1e-3, box = {0, 0, 1, 1}, material = mat}",
       "(field 'lattice': 'square' (2D) or 'cubic' (3D) expected, got 'hex')"},
      {"lpm.body{spacing = 1e-3, box = {0, 0, 1, 1}, material = mat, slowest_axis = 'z'}",
       "(field 'slowest_axis': one of 'x', 'y' expected, got 'z')"},
      {"lpm.body{lattice = 'square', model = '3d', spacing = 1, box = {0, 0, 1, 1}, material = "
       "mat}",
       "(field 'model': a square lattice takes 'plane_stress' or 'plane_strain', got '3d')"},
      {"lpm.body{model = 'plane_strian', spacing = 1, box = {0, 0, 1, 1}, material = mat}",
       "(field 'model': unknown model 'plane_strian'"},
      {"lpm.body{spacing = -1, box = {0, 0, 1, 1}, material = mat}",
       "(field 'spacing': must be > 0, got -1)"},
      {"lpm.body{spacing = 1e-3, box = {0, 0, 1, 1}, material = 5}",
       "(field 'material': lpm.material expected, got number)"},
      {"lpm.body{spacing = 1e-3, box = {0, 0, 1, 1}}",
       "(field 'material': lpm.material expected, got nil)"},
      {"lpm.body{spacing = 1e-3, box = {0, 0, 1, 1}, thickness = 0, material = mat}",
       "(field 'thickness': must be > 0, got 0)"},
      {"body:velocity_bc(nil, 'x', 1)",
       "bad argument #1 to 'velocity_bc' (lpm.Set expected, got nil)"},
      {"body:velocity_bc(all, 'q', 1)",
       "bad argument #2 to 'velocity_bc' (axis 'q' is not an axis in a 2D body (x or y))"},
      {"body:velocity_bc(all, 'x', 'fast')",
       "bad argument #3 to 'velocity_bc' (number or function expected, got string)"},
      {"body:velocity_bc(all, 'x', body)",
       "bad argument #3 to 'velocity_bc' (number or function expected, got lpm.Body)"},
      {"body:velocity_bc(none, 'x', 1)",
       "bad argument #1 to 'velocity_bc' (the set is empty (does its predicate return true "
       "anywhere?))"},
      {"body:velocity_bc(foreign, 'x', 1)",
       "bad argument #1 to 'velocity_bc' (the set belongs to another body)"},
      {"body:traction_bc(all, 'z', 1)",
       "bad argument #2 to 'traction_bc' (axis 'z' does not exist in a 2D body (x or y))"},
      {"body:fix(all, 3)", "bad argument #2 to 'fix' (axis 'x' or 'y' expected, got number)"},
      {"body:point_set(5)", "bad argument #1 to 'point_set' (function expected, got number)"},
      {"body:remove_particles()",
       "bad argument #1 to 'remove_particles' (function expected, got no value)"},
      {"body:precrack{from = {0, 0}}",
       "bad argument #1 to 'precrack' (field 'to': table of numbers expected, got nil)"},
      {"body:precrack{from = {0, 0}, to = {0, 0}}", "(field 'to': the notch has zero length"},
      {"body:precrack{from = {0, 0.002}, too = {1, 1}}",
       "(unknown field 'too' (did you mean 'to'?))"},
      {"body:precrack{from = {-1, -1}, to = {-1, -2}}", "cuts no bond: it misses the body"},
      {"body.count()", "bad argument #1 to 'count' (lpm.Body expected, got no value)"},
      {"lpm.simulation{}",
       "bad argument #1 to 'simulation' (field 'body': lpm.body expected, got nil)"},
      {"lpm.simulation{body = body, dt = -1}", "(field 'dt': must be > 0, got -1)"},
      {"lpm.simulation{body = body, dt = 1, dt_safety = 0.5}",
       "(field 'dt_safety': give dt or dt_safety, not both)"},
      {"lpm.simulation{body = elastic, damage = true}",
       "(field 'damage': true needs a material with strength and Gf)"},
      {"lpm.simulation{body = body, damage = 'yes'}",
       "(field 'damage': boolean expected, got string)"},
      {"lpm.simulation{body = body, damage_at = 'middle'}",
       "(field 'damage_at': 'step_end' (the paper's Fig. 4) or 'midpoint' expected, got 'middle')"},
      {"sim:step(-1)", "bad argument #1 to 'step' (step count must be >= 0, got -1)"},
      {"sim:step('x')", "bad argument #1 to 'step' (number expected, got string)"},
      {"sim:step(1.5)", "bad argument #1 to 'step' (number has no integer representation)"},
      {"sim.step(nil)", "bad argument #1 to 'step' (lpm.Simulation expected, got nil)"},
      {"sim:run{}", "bad argument #1 to 'run' (field 't_end': number expected, got nil)"},
      {"sim:run(5)", "bad argument #1 to 'run' (table expected, got number)"},
      {"sim:get('strain')", "bad argument #1 to 'get' (unknown field 'strain' (expected position,"},
      {"sim:get('dmage')",
       "bad argument #1 to 'get' (unknown field 'dmage' (did you mean 'damage'?))"},
      {"sim:get('damage', 3)", "bad argument #2 to 'get' (lpm.Set expected, got number)"},
      {"sim:set('stress', {})", "bad argument #1 to 'set' (unknown field to set 'stress'"},
      {"sim:set('damage', {1, 2})",
       "bad argument #2 to 'set' (damage: 50 numbers expected, got 2)"},
      {"sim:set('velocity', 5)",
       "bad argument #2 to 'set' (table or function expected, got number)"},
      {"sim:set('damage', function() return 2 end)", "damage values must lie in [0, 1]"},
      {"sim:on_step(0, print)", "bad argument #1 to 'on_step' (step interval must be >= 1, got 0)"},
      {"sim:on_step(1)", "bad argument #2 to 'on_step' (function expected, got no value)"},
      {"sim:output{file = 'x.h5'}", "bad argument #1 to 'output' (field 'every': the interval"},
      {"sim:output{file = 'x.h5', every = 1, fields = {'strain'}}",
       "(field 'fields': unknown field 'strain'"},
      {"sim:output{file = 'x.h5', every = 1, fields = {'damage', 'damage'}}",
       "(field 'fields': 'damage' given twice)"},
      {"sim:output{file = 'x.h5', every = -1}", "(field 'every': must be > 0, got -1)"},
      {"sim:output{file = 'x.h5', every = 1, series_every = 0}",
       "(field 'series_every': must be > 0, got 0)"},
      {"sim:snapshot{field = 'damage'}",
       "bad argument #1 to 'snapshot' (field 'file': string expected, got nil)"},
      {"sim:snapshot{field = 'stress', component = 'zz', file = 'x.png'}",
       "(field 'component': unknown component of stress 'zz'"},
      {"sim:snapshot{field = 'strain', file = 'x.png'}", "(field 'field': unknown field 'strain'"},
      {"sim:snapshot{field = 'damage', file = 'x.png', colormap = 'jet'}",
       "(field 'colormap': 'auto', 'sequential' or 'diverging' expected, got 'jet')"},
      {"sim:snapshot{field = 'damage', file = 'x.png', range = {1, 0}}",
       "(field 'range': {min, max} with max > min expected)"},
      {"sim:crack_tracker{name = 'a', origin = {0}, region = all_sim}",
       "bad argument #1 to 'crack_tracker' (field 'origin': 2 numbers expected, got 1)"},
      {"sim:crack_tracker{name = 'a/b', origin = {0, 0}, region = all_sim}",
       "(field 'name': a non-empty name without '/' expected, got 'a/b')"},
      {"sim:crack_tracker{name = 'a', origin = {0, 0}, region = 5}",
       "(field 'region': function or lpm.Set expected, got number)"},
      {"sim:crack_tracker{name = 'a', origin = {0, 0}, region = function() return false end}",
       "(field 'region': the region holds no particle)"},
      {"sim:reaction{name = 'r', set = 5, axis = 'y'}",
       "bad argument #1 to 'reaction' (field 'set': lpm.Set expected, got number)"},
      {"sim:reaction{name = 'r', set = foreign, axis = 'y'}",
       "(field 'set': the set belongs to another body)"},
      {"sim:reaction{name = 'r', set = all_sim, axis = 'w'}",
       "(field 'axis': axis 'w' is not an axis in a 2D body (x or y))"},
      {"sim:reaction{name = 'r', set = all_sim, axis = 'x', velocity_bc = 1}",
       "(field 'velocity_bc': give either velocity_bc or set and axis, not both)"},
      {"sim:reaction{name = 'r', velocity_bc = all_sim}",
       "(field 'velocity_bc': lpm.VelocityBC expected, got lpm.Set)"},
      {"sim:reaction{name = 'r', velocity_bc = foreign_bc}",
       "(field 'velocity_bc': the condition belongs to another body)"},
      {"sim:reaction_value('nope')", "bad argument #1 to 'reaction_value' (no reaction 'nope'"},
      {"sim:constraint_force(5)",
       "bad argument #1 to 'constraint_force' (lpm.VelocityBC expected, got number)"},
      {"sim:constraint_force(foreign_bc)",
       "bad argument #1 to 'constraint_force' (the condition belongs to another body)"},
      {"sim:summary{n = {}}",
       "bad argument #1 to 'summary' (value of 'n': number, string or boolean expected, got "
       "table)"},
      {"sim:stable_dt(1)", "bad argument #1 to 'stable_dt' (at least 2 iterations expected)"},
      {"sim.dt = 1", "cannot set sim.dt: a simulation's fields are read-only"},
      {"lpm.ramp(1, 0)", "bad argument #2 to 'ramp' (t0 must be > 0, got 0)"},
      {"lpm.ramp('a', 1)", "bad argument #1 to 'ramp' (number expected, got string)"},
      {"lpm.wave_speeds(mat)", "bad argument #2 to 'wave_speeds' (model expected"},
      {"lpm.wave_speeds(mat, '2d')", "bad argument #2 to 'wave_speeds' (unknown model '2d'"},
      {"lpm.wave_speeds(5, '3d')",
       "bad argument #1 to 'wave_speeds' (lpm.material expected, got number)"},
      {"lpm.param(5)", "bad argument #1 to 'param' (string expected, got number)"},
      {"lpm.param('x', {})",
       "bad argument #2 to 'param' (number, string or boolean default expected, got table)"},
  };
  Interpreter lua;
  // `body` stays mutable; `sim` is made from a body of its own, whose set is `all_sim`.
  run_ok(lua, std::string(kSmallBody) + R"lua(
all = body:point_set(function() return true end)
none = body:point_set(function() return false end)
other = lpm.body{spacing = 1e-3, box = {0, 0, 0.002, 0.002}, material = mat}
foreign = other:point_set(function() return true end)
foreign_bc = other:fix(foreign, "x")
elastic = lpm.body{spacing = 1e-3, box = {0, 0, 0.002, 0.002},
                   material = lpm.material{E = 1e9, nu = 0.2, rho = 1000}}
simbody = lpm.body{spacing = 1e-3, box = {0, 0, 0.010, 0.005}, material = mat}
all_sim = simbody:point_set(function() return true end)
sim = lpm.simulation{body = simbody}
)lua");
  for (const Case& c : cases) {
    const std::string code = c.code;
    const std::string error = run_error(lua, code);
    INFO(code);
    CHECK_MESSAGE(contains(error, c.message), error);
    CHECK_MESSAGE(error.rfind("test:1: ", 0) == 0, error);  // the line of the call
  }
}

TEST_CASE("an unwritable output path is refused before the run starts") {
  Interpreter lua;
  run_ok(lua, std::string(kSmallBody) + "sim = lpm.simulation{body = body}");
  const std::string error = run_error(
      lua, "\nsim:output{file = '/nonexistent-dir/run.h5', every = 1e-6}\nsim:run{t_end = 1e-6}");
  CHECK(error.rfind("test:2: cannot write output file '/nonexistent-dir/run.h5': directory "
                    "'/nonexistent-dir' does not exist",
                    0) == 0);
  CHECK(eval(lua, "sim.step_count") == 0);
  // A directory is no file either.
  TempDir dir;
  CHECK(contains(run_error(lua, "sim:output{file = '" + dir.path().string() + "', every = 1}"),
                 "it is a directory"));
}

TEST_CASE("trackers and reactions are declared before the series start") {
  TempDir dir;
  Interpreter lua;
  run_ok(lua, std::string(kSmallBody) +
                  "top = body:point_set(function(x, y) return y > 4e-3 end)"
                  " sim = lpm.simulation{body = body}"
                  " sim:output{file = '" +
                  dir / "r.h5" +
                  "', every = 1e-6}"
                  " sim:crack_tracker{name = 'early', origin = {0, 0}, region = top}"
                  " sim:step(1)");
  CHECK(contains(run_error(lua, "sim:reaction{name = 'late', set = top, axis = 'y'}"),
                 "the output series are already being written"));
  CHECK(contains(run_error(lua, "sim:crack_tracker{name = 'early', origin = {0, 0}, region = top}"),
                 "a crack tracker 'early' exists already"));
  CHECK(
      contains(run_error(lua, "sim:output{file = 'other.h5', every = 1}"), "writes its output to"));
  // Re-entering the run loop from a callback is refused.
  CHECK(contains(run_error(lua, "sim:on_step(1, function(s) s:step(1) end) sim:step(1)"),
                 "the simulation is already running"));
}
