-- A small notched plate pulled apart at its top and bottom edges: the demo case of the
-- scripting tests (800 particles, well under a second).
local dp    = lpm.param("dp", 1e-3)        -- particle spacing [m]
local v0    = lpm.param("v0", 0.3)         -- edge speed [m/s]
local t_end = lpm.param("t_end", 8e-6)     -- end time [s]
local out   = lpm.param("out", "")         -- HDF5 output file ("" for none)

local concrete = lpm.material{E = 32e9, nu = 0.2, rho = 2450, strength = 3e6, Gf = 3.0}

body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, 0.04, 0.02},
                thickness = 0.01, model = "plane_stress", material = concrete}
body:precrack{from = {0, 0.01}, to = {0.01, 0.01}}          -- an edge notch, 10 mm long

local top    = body:point_set(function(x, y) return y > 0.02 - dp end)
local bottom = body:point_set(function(x, y) return y < dp end)
body:velocity_bc(top, "y", lpm.ramp(v0, 1e-6))
body:velocity_bc(bottom, "y", function(t) return -math.min(v0, v0 * t / 1e-6) end)

sim = lpm.simulation{body = body, damage = true}
crack = sim:crack_tracker{name = "notch", origin = {0.01, 0.01},
                          region = function(x, y) return x > 0.01 end}
pull = sim:reaction{name = "top", set = top, axis = "y"}
if out ~= "" then
  sim:output{file = out, every = t_end / 4, fields = {"displacement", "velocity", "damage", "stress"}}
end
if not lpm.console then
  sim:run{t_end = t_end}
  sim:summary{crack_length = crack:length(), steps = sim.step_count}
end
