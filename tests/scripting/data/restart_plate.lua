-- The notched plate of notched_plate.lua, loaded harder so that its crack runs, with
-- checkpoints every 3 µs and a record persisted across restarts; `die` ends the process
-- abruptly at a step (os.exit without closing anything), as a crash or kill -9 would.
local dp    = lpm.param("dp", 0.5e-3)
local t_end = lpm.param("t_end", 30e-6)
local out   = lpm.param("out", "plate.h5")
local die   = lpm.param("die", 0)

local concrete = lpm.material{E = 32e9, nu = 0.2, rho = 2450, strength = 3e6, Gf = 3.0}
local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, 0.04, 0.02},
                      thickness = 0.01, model = "plane_stress", material = concrete}
body:precrack{from = {0, 0.01}, to = {0.01, 0.01}}
local top    = body:point_set(function(x, y) return y > 0.02 - dp end)
local bottom = body:point_set(function(x, y) return y < dp end)
body:velocity_bc(top, "y", lpm.ramp(0.6, 1e-6))
body:velocity_bc(bottom, "y", function(t) return -math.min(0.6, 0.6 * t / 1e-6) end)

local sim = lpm.simulation{body = body, damage = true}
local crack = sim:crack_tracker{name = "notch", origin = {0.01, 0.01},
                                region = function(x, y) return x > 0.01 end}
sim:reaction{name = "top", set = top, axis = "y"}
sim:output{file = out, every = t_end / 6, fields = {"displacement", "damage", "stress"},
           checkpoint_every = 3e-6}

local rec = {t = {}, len = {}, peak = 0}
local function record()
  rec.t[#rec.t + 1] = sim.time
  rec.len[#rec.len + 1] = crack:path_length()
  rec.peak = math.max(rec.peak, math.abs(sim:reaction_value("top")))
end
record()
sim:persist("rec", rec)
sim:on_step(7, function()
  record()
  if die > 0 and sim.step_count >= die then os.exit(9, false) end
end)
for _, t in ipairs{5e-6, 10e-6, t_end} do sim:run{t_end = t} end
record()
sim:summary{crack = crack:path_length(), records = #rec.t, peak = rec.peak,
            last_record = rec.t[#rec.t], restored = sim.restored_from or "no"}
