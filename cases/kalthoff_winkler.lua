--[[ Kalthoff–Winkler: a steel plate with two edge notches hit between them.

Problem. A 100 × 200 mm plate of maraging steel has two notches, 50 mm long, cut from the
impacted edge x = 0 at y = 75 and y = 125 mm. A projectile hits the edge between the
notches; it is modelled as a prescribed velocity in +x on that edge, ramped over 1 µs to
16.5 m/s (Eq. 19). At this impact speed the notch tips fail in tension and two brittle
cracks run at about 70° from the x axis towards the far corners (Kalthoff & Winkler 1987).

Sources. Paper Section 3.1 (material, ramp, remove-particle notches, the 1766.27 J/m
reference); docs/benchmarks.md §1 (geometry confirmed from CabanaPD,
Peridynamics.jl and RACCOON inputs).

Model. Full plate (no symmetry used), plane stress, 2D square lattice with spacing dp.
Each notch removes one layer of particles (the paper's RP method): the row just below
y = 75 mm and its mirror image, the row just above y = 125 mm, for x < 50 mm, so the model
is exactly symmetric about y = 100 mm.

Sample runs.
  lpm run cases/kalthoff_winkler.lua                       -- dp = 0.5 mm, ~20 s
  lpm run cases/kalthoff_winkler.lua dp=0.25e-3            -- the paper's 0.25 mm
  lpm run cases/kalthoff_winkler.lua dp=0.125e-3 out=kw125.h5
  lpm run cases/kalthoff_winkler.lua dp=0.0625e-3          -- reachable; hours here

Expected (paper and benchmarks.md): crack initiation at the notch tip at about 25 µs; crack
angle about 70° (65–75° band) over the first 64 µs; dissipated energy per crack (Eq. 12)
towards G_f · 75 mm / sin 70° = 1766.27 J/m; tip speed below the Rayleigh speed 2803 m/s;
a pattern symmetric about y = 100 mm.

Measures. The paper's Eq. 12 (G_f × the tip's path) and Eq. 11 (the tip's displacement over
time) overestimate on a band a few particles wide, where the farthest particle hops across
the band; they are kept as *_eq12 and *_eq11. The headline values use the tracker's
resampled path (tracker:path_length(), vertices `path_spacing` apart: hops inside the band
add at most sqrt(s² + w²) − s per vertex) and its least-squares speed over `speed_window`
(tracker:max_speed()); the energy balance W_ext − K − U is the third, tracker-free figure.

Summary (/summary of the output file):
  crack_angle_deg                      upper tip angle from the x axis at 64 µs [°]
  dissipated_energy_per_crack          G_f × resampled path of the upper crack [J/m]
  dissipated_energy_lower              the same for the lower crack [J/m]
  dissipated_energy_eq12               G_f × Eq. 12 path of the upper crack [J/m]
  dissipated_energy_balance_per_crack  (W_ext − K − U) per unit depth / 2 cracks [J/m]
  initiation_time                      first fully damaged particle of the upper tracker [s]
  max_tip_speed                        largest fitted speed of the upper crack [m/s]
  max_tip_speed_eq11                   largest Eq. 11 speed over speed_window [m/s]
  symmetry_error                       mirror mismatch of the damage about y = 100 mm
  reference_dissipated_energy, rayleigh_speed   the references 1766.27 J/m and 2803 m/s

The run ends with a table of four quantities beside the paper's references and bands
(docs/benchmarks.md; cases/lib/reference.lua): the angle (65-75 deg), U_d per crack
(1766.27 J/m +- 10%), the energy balance per crack over U_d (1 +- 0.2) and the largest tip
speed (below c_R), and the line 'kalthoff_winkler: N of M reference quantities in band'.
]]

local analysis = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/analysis.lua")
local options = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/options.lua")
local reference = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/reference.lua")

local dp    = lpm.param("dp", 0.5e-3)          -- particle spacing [m]
local t_end = lpm.param("t_end", 90e-6)        -- simulated time [s]
local out   = lpm.param("out", "kalthoff_winkler.h5")
-- Simulated seconds between checkpoints (none by default); restart=<out stem>.checkpoint.h5
-- continues a stopped run from the last one (docs/output.md).
local checkpoint_every = lpm.param("checkpoint_every")
local speed_window = lpm.param("speed_window", 2e-6)  -- window of both tip speeds [s]
local path_spacing = lpm.param("path_spacing", 5 * dp)  -- vertex spacing of the path [m]

-- Geometry [m] --------------------------------------------------------------------------
local W, H = 0.100, 0.200          -- plate: x (impact direction) × y
local notch_len = 0.050
local y_low, y_up = 0.075, 0.125   -- notch lines
local y_mid = 0.100
local v0, t0 = 16.5, 1e-6          -- Eq. 19 ramp

local steel = lpm.material{E = 190e9, nu = 0.3, rho = 8000, strength = 1.9e9, Gf = 22130}
local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, W, H},
                      thickness = 0.009, model = "plane_stress", material = steel}

-- Remove-particle notches: one row each, mirror images about y = 100 mm.
body:remove_particles(function(x, y)
  return x < notch_len and ((y < y_low and y > y_low - dp) or (y > y_up and y < y_up + dp))
end)

local impact = body:point_set(function(x, y) return x < dp and y > y_low and y < y_up end)
body:velocity_bc(impact, "x", lpm.ramp(v0, t0))

local sim = lpm.simulation(options.simulation{body = body, damage = true})

-- Crack tips: the farthest fully damaged particle from each notch tip, beyond its notch
-- line (the cracks run away from the centre line) and away from the impacted edge; this
-- keeps out the damage that the reflected wave may cause at the back face near y = 100 mm.
local upper = sim:crack_tracker{name = "upper", origin = {notch_len, y_up},
  region = function(x, y) return y > y_up - 2 * dp and x > notch_len - 5 * dp end,
  path_spacing = path_spacing, speed_window = speed_window}
local lower = sim:crack_tracker{name = "lower", origin = {notch_len, y_low},
  region = function(x, y) return y < y_low + 2 * dp and x > notch_len - 5 * dp end,
  path_spacing = path_spacing, speed_window = speed_window}

sim:output{file = out, every = 10e-6, fields = {"damage", "displacement", "velocity", "stress"},
           checkpoint_every = checkpoint_every}

-- Record the tips every 0.5 µs: the Eq. 11 speed over speed_window, and the angle.
local rec_up, rec_low, record = analysis.record_tips(sim, upper, lower, 0.5e-6)

local stem = out:gsub("%.h5$", "")
analysis.run_with_pictures(sim, {25e-6, 45e-6, 64e-6, t_end}, t_end, stem, 2)
record()

-- Summary ----------------------------------------------------------------------------------
local t_init = upper:initiation_time()
local angle = 0 / 0
if t_init then
  local k = analysis.at_time(rec_up, math.min(64e-6, t_end))
  angle = analysis.angle_deg({notch_len, y_up}, {rec_up.x[k], rec_up.y[k]})
end
local e = sim:energy()
sim:summary{
  crack_angle_deg = angle,
  dissipated_energy_per_crack = steel.Gf * upper:path_length(),  -- J/m
  dissipated_energy_lower = steel.Gf * lower:path_length(),
  dissipated_energy_eq12 = steel.Gf * upper:length(),             -- Eq. 12, J/m
  dissipated_energy_balance_per_crack = e.dissipated_balance_per_depth / 2,  -- two cracks
  initiation_time = t_init or 0 / 0,
  max_tip_speed = upper:max_speed(),
  max_tip_speed_eq11 = analysis.max_speed(rec_up, speed_window),
  symmetry_error = analysis.mirror_mismatch(sim, 2, y_mid, dp),
  reference_dissipated_energy = 1766.27,
  rayleigh_speed = 2803,
}
-- The paper's reference values and bands (docs/benchmarks.md, docs/validation.md §1).
local U_d = steel.Gf * upper:path_length()
reference.report("kalthoff_winkler", {
  {"crack angle [deg], first 64 us", angle, "about 70 (experiment)", 65, 75},
  {"U_d per crack [J/m]", U_d, "1766.27 (straight crack at 70 deg)", 0.9 * 1766.27, 1.1 * 1766.27},
  {"energy balance per crack / U_d", e.dissipated_balance_per_depth / 2 / U_d, "1 (G_f per area)", 0.8, 1.2},
  -- No crack, no speed: NaN, out of band, rather than a speed of 0 in it.
  {"max tip speed [m/s]", t_init and upper:max_speed() or 0 / 0, "below c_R = 2803", nil, 2803},
})
