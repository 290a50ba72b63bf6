// The Lua API fuzzed: every public function and method, called with wrong types, NaN, ±inf,
// negative, zero, huge values, empty and odd tables, one and two arguments, and every
// option of the constructors set to each of them. Each call must either succeed or raise
// a Lua error whose message starts with a position ("test:<line>:"); none may crash the
// process (a crash fails the whole test binary); no constructor option accepts NaN or
// ±inf. Accepting is fine otherwise: getters ignore extra arguments, as Lua's own do, and
// 0.5 or 1e300 are legal values of many options. The counts are printed.
#include <doctest/doctest.h>

#include <unistd.h>

#include <string>

#include "support.hpp"

using namespace lpm::test;

namespace {

// The fuzzer, in Lua. fresh() builds new objects for every call, so that a call that
// succeeds (and, say, removes every particle) does not change what the next one sees.
const char* const kFuzz = R"lua(
local values = {0 / 0, math.huge, -math.huge, -1, 0, 0.5, 1e300, -1e-300, "x", "", true, false,
                {}, {1, 2, 3}, {x = 1}, {{}}, function() end, function() return 0 / 0 end,
                coroutine.create(function() end)}
local mat_args = {E = 30e9, nu = 0.2, rho = 2400, strength = 3e6, Gf = 3}
local function fresh()
  local o = {}
  o.mat = lpm.material(mat_args)
  o.body = lpm.body{lattice = "square", spacing = 1e-3, box = {0, 0, 0.006, 0.004}, material = o.mat}
  o.set = o.body:point_set(function(x, y) return y < 0.001 end)
  o.top = o.body:point_set(function(x, y) return y > 0.003 end)
  o.bc = o.body:velocity_bc(o.top, "y", 0.1)
  o.sim_body = lpm.body{lattice = "square", spacing = 1e-3, box = {0, 0, 0.006, 0.004}, material = o.mat}
  local support = o.sim_body:point_set(function(x, y) return y < 0.001 end)
  o.sim_body:fix(support)
  o.sim = lpm.simulation{body = o.sim_body}
  o.tracker = o.sim:crack_tracker{name = "c", origin = {0, 0}, region = function() return true end}
  o.reaction = o.sim:reaction{name = "r", set = support, axis = "y"}
  o.ramp = lpm.ramp(1, 1e-6)
  return o
end

local counts = {calls = 0, errors = 0, ok = 0, unlocated = 0, nonfinite_accepted = 0}
local unlocated = {}
local function try(label, f)
  counts.calls = counts.calls + 1
  if os.getenv("LPM_FUZZ_TRACE") then io.stderr:write(label, "\n") end
  local ok, err = pcall(f)
  if ok then
    counts.ok = counts.ok + 1
    if os.getenv("LPM_FUZZ_TRACE") then io.stderr:write("accepted ", label, "\n") end
  else
    counts.errors = counts.errors + 1
    if type(err) ~= "string" or not err:match("^test:%d+: ") then
      counts.unlocated = counts.unlocated + 1
      if #unlocated < 10 then unlocated[#unlocated + 1] = label .. " -> " .. tostring(err) end
    end
  end
end

-- Methods of a handle: its metatable's method table (as help() and Tab find them).
local function methods(obj)
  local mt = debug.getmetatable(obj)
  local index = mt and rawget(mt, "__index")
  local m = type(index) == "table" and index or (type(index) == "function" and select(2, debug.getupvalue(index, 1)))
  local names = {}
  if type(m) == "table" then for k, v in pairs(m) do if type(v) == "function" then names[#names + 1] = k end end end
  table.sort(names)
  return names
end

-- Long-running calls get bounded arguments only (a huge t_end would run for hours).
local skip = {["sim:run"] = true}

local probe = fresh()
local handles = {"mat", "body", "set", "bc", "sim", "tracker", "reaction", "ramp"}
for _, h in ipairs(handles) do
  for _, name in ipairs(methods(probe[h])) do
    local label = h .. ":" .. name
    if not skip[label] then
      try(label .. "()", function() local o = fresh(); return o[h][name](o[h]) end)
      for i, v in ipairs(values) do
        try(label .. "(#" .. i .. ")", function() local o = fresh(); return o[h][name](o[h], v) end)
        try(label .. "(#" .. i .. ", #" .. i .. ")", function() local o = fresh(); return o[h][name](o[h], v, v) end)
        try(label .. "{#" .. i .. "}", function() local o = fresh(); return o[h][name](o[h], {v}) end)
      end
    end
  end
end
-- sim:run with bounded values only.
for _, t in ipairs({0 / 0, -1, 0, "x", {}, true}) do
  try("sim:run{t_end}", function() local o = fresh(); return o.sim:run{t_end = t} end)
end
-- The module's functions, and every option of the constructors set to each value.
for _, name in ipairs({"material", "body", "simulation", "ramp", "wave_speeds", "param"}) do
  try("lpm." .. name .. "()", function() return lpm[name]() end)
  for i, v in ipairs(values) do
    try("lpm." .. name .. "(#" .. i .. ")", function() return lpm[name](v) end)
    try("lpm." .. name .. "(#" .. i .. ", #" .. i .. ")", function() return lpm[name](v, v) end)
  end
end
local function with(base, key, v)
  local t = {}
  for k, x in pairs(base) do t[k] = x end
  t[key] = v
  return t
end
local body_args = {lattice = "square", spacing = 1e-3, box = {0, 0, 0.006, 0.004}, thickness = 0.01,
                   model = "plane_stress", material = probe.mat}
local sim_opts = {"damage", "dt", "dt_safety", "allow_unstable_dt", "regularization", "lstar_factor",
                  "lstar", "H_S", "tension_only_damage", "damage_at", "stability_check_every", "nonsense"}
-- NaN and ±inf (values 1-3) must never be accepted as a constructor option.
local function option(label, i, f)
  local before = counts.ok
  try(label, f)
  if i <= 3 and counts.ok > before then
    counts.nonfinite_accepted = counts.nonfinite_accepted + 1
    unlocated[#unlocated + 1] = label .. " accepted value #" .. i
  end
end
for i, v in ipairs(values) do
  for k in pairs(mat_args) do option("material." .. k, i, function() return lpm.material(with(mat_args, k, v)) end) end
  for k in pairs(body_args) do option("body." .. k, i, function() return lpm.body(with(body_args, k, v)) end) end
  for _, k in ipairs(sim_opts) do
    option("simulation." .. k, i, function()
      local o = fresh()
      return lpm.simulation{body = o.body, [k] = v}
    end)
  end
end
return counts, unlocated
)lua";

}  // namespace

TEST_CASE("the Lua API fuzzed: every call errors with a position or succeeds, none crashes") {
  TempDir dir;  // calls that take file names write here
  struct Cwd {  // back to the previous directory however the test ends
    std::string saved = std::filesystem::current_path().string();
    ~Cwd() { (void)!::chdir(saved.c_str()); }
  } cwd;
  REQUIRE(::chdir(dir.path().c_str()) == 0);
  lpm::scripting::Interpreter lua;
  run_ok(lua, std::string("counts, unlocated = (function() ") + kFuzz + " end)()");
  const double calls = eval(lua, "counts.calls"), errors = eval(lua, "counts.errors");
  const double unlocated = eval(lua, "counts.unlocated");
  MESSAGE("fuzz: " << calls << " calls, " << errors << " Lua errors, " << eval(lua, "counts.ok")
                   << " accepted, " << unlocated << " errors without a position");
  const std::string examples = eval_string(lua, "table.concat(unlocated, '\\n')");
  INFO(examples);
  CHECK(calls > 3000);
  CHECK(errors > 0);
  CHECK(unlocated == 0);
  CHECK(eval(lua, "counts.nonfinite_accepted") == 0);
}
