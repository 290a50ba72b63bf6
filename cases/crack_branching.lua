--[[ Dynamic crack branching in a pre-notched plate under a tensile traction step.

Problem. A 100 × 40 mm plate with a 50 mm notch along its centre line y = 20 mm, from the
left edge, is pulled by a traction of 1 MPa applied as a step at t = 0 on the top and
bottom edges and held. The crack runs from the notch tip, accelerates and branches into
two symmetric branches.

Sources. Paper Section 3.2 (material, remove-bond notch, particle sizes, "0.5 mm ≈ 16,000
particles"); docs/benchmarks.md §2 (geometry, loading, time span; the
branching onset 31–34 µs near x ≈ 65 mm and the energies are phase-field data of Mandal,
Nguyen & Wu, EFM 2020, marked [D]/[C] there).

Model. Plane stress, square lattice of spacing dp, remove-bond notch: every bond crossing
the segment (0, 20 mm)–(50 mm, 20 mm) is cut (the particle rows lie at 20 ± dp/2).

Sample runs.
  lpm run cases/crack_branching.lua                    -- dp = 0.5 mm (16,000 particles)
  lpm run cases/crack_branching.lua dp=0.25e-3
  lpm run cases/crack_branching.lua dp=0.125e-3 t_end=100e-6

Expected: two branches symmetric about y = 20 mm; branching between x = 60 and 70 mm at
about 31–34 µs (phase field); tip speed below 0.6 c_R = 1271 m/s (c_R = 2119 m/s in that
literature; 2112 m/s plane-stress Rayleigh speed of this material); dissipated energy at
80 µs 0.34–0.39 J/m (phase field).

Branch detection. Two trackers start at the notch tip, one restricted to y ≥ 20 mm and one
to y ≤ 20 mm. Before branching both follow the single crack along the centre line; the
branching point is the last recorded tip position within `branch_offset` (default
max(2 dp, 1 mm)) of the centre line before the upper tip leaves that band for good.
Dissipated energy counts the common stem once: G_f (L_up + L_low − L_stem).

Measures. L is the trackers' resampled path (tracker:path_length(), vertices `path_spacing`
apart, so hops across a band a few particles wide add at most sqrt(s² + w²) − s per
vertex); the paper's Eq. 12 path (tracker:length()) is kept as dissipated_energy_eq12, the
energy balance W_ext − K − U as a third figure. max_tip_speed is the largest least-squares
speed of the path over `speed_window` (tracker:max_speed()); max_tip_speed_eq11 the Eq. 11
speed of the Eq. 12 path over the same window.

Summary:
  branched                     1 when both tips left the centre band, else 0
  branching_time, branching_x  the branching point [s], [m] (NaN without branching)
  branch_angle_deg             mean of the branch angles from the x axis [°]; also
                               branch_angle_upper_deg, branch_angle_lower_deg
  max_tip_speed                largest fitted speed of either tracker [m/s]
  max_tip_speed_eq11           largest Eq. 11 speed over speed_window [m/s]
  dissipated_energy            G_f (L_up + L_low − L_stem), resampled paths [J/m]
  dissipated_energy_eq12       the same with the Eq. 12 paths [J/m]
  dissipated_energy_balance    (W_ext − K − U) per unit depth: all damage [J/m]
  symmetry_error               mirror mismatch of the damage about y = 20 mm
  initiation_time              first fully damaged particle of the upper tracker [s]
  branch_length_ratio          the shorter branch's resampled path over the longer's at the
                               end, the common stem excluded (NaN without branching)

The run ends with a table of its reference quantities (docs/benchmarks.md §2;
cases/lib/reference.lua): the branching point, the balance's dissipated energy at 80 µs, both
branches grown (ratio at least 0.8) and the tip speed below 0.6 c_R, and the line
'crack_branching: N of M reference quantities in band'.
]]

local analysis = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/analysis.lua")
local reference = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/reference.lua")
local options = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/options.lua")

local dp    = lpm.param("dp", 0.5e-3)
local t_end = lpm.param("t_end", 80e-6)
local out   = lpm.param("out", "crack_branching.h5")
-- Simulated seconds between checkpoints (none by default); restart=<out stem>.checkpoint.h5
-- continues a stopped run from the last one (docs/output.md).
local checkpoint_every = lpm.param("checkpoint_every")
local speed_window = lpm.param("speed_window", 2e-6)  -- window of both tip speeds [s]
local path_spacing = lpm.param("path_spacing", 5 * dp)  -- vertex spacing of the path [m]
local branch_offset = lpm.param("branch_offset", math.max(2 * dp, 1e-3))
-- slowest_axis=x numbers the particles with x slowest, so that under mpirun the processes'
-- slabs cut the 100 mm length instead of the 40 mm height (the same body; lpm.body).
local slowest_axis = lpm.param("slowest_axis", "y")

local W, H, yc, notch = 0.100, 0.040, 0.020, 0.050
local traction = 1e6

-- strength= a random field with cov= (and correlation_length=, seed=; cases/lib/options.lua)
local concrete = lpm.material{E = 32e9, nu = 0.2, rho = 2450, strength = options.strength(4.5e6),
                              Gf = 3}
local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, W, H}, thickness = 1e-3,
                      model = "plane_stress", material = concrete, slowest_axis = slowest_axis}
body:precrack{from = {0, yc}, to = {notch, yc}}

local top = body:point_set(function(x, y) return y > H - dp end)
local bottom = body:point_set(function(x, y) return y < dp end)
body:traction_bc(top, "y", traction)
body:traction_bc(bottom, "y", -traction)

local sim = lpm.simulation(options.simulation{body = body, damage = true})
local up = sim:crack_tracker{name = "upper", origin = {notch, yc},
  region = function(x, y) return y >= yc and x > notch - 2 * dp end,
  path_spacing = path_spacing, speed_window = speed_window}
local low = sim:crack_tracker{name = "lower", origin = {notch, yc},
  region = function(x, y) return y <= yc and x > notch - 2 * dp end,
  path_spacing = path_spacing, speed_window = speed_window}

sim:output{file = out, every = 10e-6, fields = {"damage", "displacement", "velocity", "stress"},
           checkpoint_every = checkpoint_every}

local rec_up, rec_low, record = analysis.record_tips(sim, up, low, 0.5e-6)

local stem = out:gsub("%.h5$", "")
analysis.run_with_pictures(sim, {30e-6, 40e-6, 60e-6, t_end}, t_end, stem, 2)
record()

-- Branching: the last sample before the upper tip leaves the centre band for good.
local n = #rec_up.t
local k_branch = nil
for i = n, 1, -1 do
  if math.abs(rec_up.y[i] - yc) <= branch_offset then k_branch = i; break end
end
local branched = k_branch ~= nil and k_branch < n and math.abs(rec_up.y[n] - yc) > branch_offset
                 and math.abs(rec_low.y[n] - yc) > branch_offset
local summary = { branched = branched and 1 or 0 }
local L_stem, P_stem = 0.0, 0.0  -- the stem's Eq. 12 and resampled path lengths
if branched then
  summary.branching_time = rec_up.t[k_branch]
  summary.branching_x = rec_up.x[k_branch]
  local a_up = analysis.angle_deg({rec_up.x[k_branch], rec_up.y[k_branch]}, {rec_up.x[n], rec_up.y[n]})
  local a_low = -analysis.angle_deg({rec_low.x[k_branch], rec_low.y[k_branch]}, {rec_low.x[n], rec_low.y[n]})
  summary.branch_angle_deg = 0.5 * (a_up + a_low)
  summary.branch_angle_upper_deg, summary.branch_angle_lower_deg = a_up, a_low
  L_stem, P_stem = rec_up.len[k_branch], rec_up.path[k_branch]
else
  summary.branching_time, summary.branching_x, summary.branch_angle_deg = 0 / 0, 0 / 0, 0 / 0
  L_stem = math.min(up:length(), low:length())
  P_stem = math.min(up:path_length(), low:path_length())
end
summary.max_tip_speed = math.max(up:max_speed(), low:max_speed())
summary.max_tip_speed_eq11 = math.max(analysis.max_speed(rec_up, speed_window),
                                      analysis.max_speed(rec_low, speed_window))
summary.dissipated_energy = concrete.Gf * (up:path_length() + low:path_length() - P_stem)  -- J/m
summary.dissipated_energy_eq12 = concrete.Gf * (up:length() + low:length() - L_stem)  -- Eq. 12
summary.dissipated_energy_balance = sim:energy().dissipated_balance_per_depth          -- J/m
summary.symmetry_error = analysis.mirror_mismatch(sim, 2, yc, dp)
summary.initiation_time = up:initiation_time() or 0 / 0
-- Both branches are measured from the branching point; a lagging branch that arrested is
-- short however long the leader runs.
-- A branch that barely grew can measure a path shorter than the common stem (the trackers
-- resample the stem each in its own way): its length is then zero, not negative.
local L_up = math.max(0, up:path_length() - P_stem)
local L_low = math.max(0, low:path_length() - P_stem)
summary.branch_length_ratio = branched and math.min(L_up, L_low) / math.max(L_up, L_low) or 0 / 0
sim:summary(summary)

-- The reference values and bands of docs/benchmarks.md §2 (phase field, Mandal et al. 2020,
-- and the paper's 0.6 c_R with c_R = 2119 m/s of that literature).
local t_ref = math.abs(t_end - 80e-6) <= 1e-9 and "at 80 us" or
              string.format("at 80 us (this run ends at %.4g us)", t_end * 1e6)
reference.report("crack_branching", {
  {"branching x [mm]", summary.branching_x * 1e3, "about 65 (phase field)", 60, 70},
  {"branching time [us]", summary.branching_time * 1e6, "31-34 (phase field)", 28, 40},
  {"U_d, energy balance [J/m]", summary.dissipated_energy_balance, "0.34-0.39 " .. t_ref, 0.34, 0.39},
  {"branch length ratio", summary.branch_length_ratio, "1 (symmetric branches)", 0.8, 1},
  {"max tip speed [m/s]", up:initiation_time() and summary.max_tip_speed or 0 / 0,
   "below 0.6 c_R = 1271", nil, 0.6 * 2119},
})
