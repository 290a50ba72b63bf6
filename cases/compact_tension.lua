--[[ Dynamic compact tension of a U-shaped concrete specimen (Ožbolt et al. 2011).

Problem. A 200 × 200 mm concrete specimen, 25 mm thick, has a 50 mm wide slot from the top
edge down to a semicircular end; the inner face of the right leg is pulled in +x with the
Eq. 19 ramp to speed U, the inner face of the left leg is held (v_x = 0). At low rates a
single mode-I crack runs down from the arc; at high rates it branches (at about 125 µs in
the paper).

Sources. Paper Section 3.4 (material, Dp = 2 mm, t0 = 200 µs, the four rates, reaction
Σ σ_xx ΔA over the support with ΔA = t_h Dp, plane stress / plane strain / 3D);
docs/benchmarks.md §4.

GEOMETRY IS A RECONSTRUCTION [U]: the experiment's drawing was not available. Everything
about it is in the `geometry` table below — change it there. Slot 50 mm wide centred at
x = 100 mm from the top edge down to y = 100 mm, ending in a semicircle of radius 25 mm
(lowest point y = 75 mm); loaded and supported faces: 150 < y < 200 mm on the inner faces
of the legs.

Sample runs.
  lpm run cases/compact_tension.lua U=0.304 t_end=500e-6
  lpm run cases/compact_tension.lua U=3.993
  lpm run cases/compact_tension.lua U=3.993 model=plane_strain
  lpm run cases/compact_tension.lua U=3.993 model=3d

Expected: one mode-I crack at U = 0.304 and 1.375 m/s; branching at 3.318 and 3.993 m/s
(about 125 µs); similar reaction forces and patterns in plane stress, plane strain and 3D.

Branch detection. Circles centred at the bottom of the arc, radii from max(5 dp, 10 mm)
to 60 mm (short of the loaded faces and the bottom edge), are sampled every 5 µs; a
single crack from the arc crosses each circle once, a branched one twice
(analysis.crack_counter: runs of particles with D >= 0.95 along the circle, gaps under
5 dp merged). The specimen has branched when, outside a circle crossed once, at least two
circles are crossed twice or more: one crack has turned into two. (At low rates two damage
ridges can leave the arc and merge into one crack further down; inside-out they do not
count.) branching_time is the first sample at which that holds, branching_radius the
first circle crossed twice then. Two crack trackers (left and right of the centre line, below
the arc) give the tip speed and the crack length.

Measures. Crack lengths are the trackers' resampled paths (tracker:path_length(), vertices
`path_spacing` apart: hops across a band a few particles wide add at most sqrt(s² + w²) − s
per vertex) next to the paper's Eq. 12 paths (tracker:length()). A single crack on the
centre line may be seen by both trackers, so the energies count the common stem once, as
in crack_branching.lua: G_f (L_left + L_right − L_stem), L_stem the shorter of the two at
branching_time (a little of the branches is grown by then: an upper bound of the stem), or
at the end without branching. The energy balance W_ext − K − U needs no tracker (3D: per
metre of the 25 mm thickness). Tip speeds are the least-squares speeds of the path over
`speed_window` (tracker:max_speed()) next to Eq. 11 over that window.

Summary:
  branched                   0/1; branching_time [s], branching_radius [m] (NaN without)
  max_crossings              the most crossings of one circle
  peak_reaction              N, Σ σ_xx ΔA over the support
  peak_load_force            N, the force the loading face applies
  max_tip_speed              largest fitted speed of either tracker [m/s]
  max_tip_speed_eq11         largest Eq. 11 speed over speed_window [m/s]
  dissipated_energy          G_f (L_left + L_right − L_stem), resampled paths [J/m]
  dissipated_energy_eq12     the same with the Eq. 12 paths [J/m]
  dissipated_energy_balance  (W_ext − K − U) per unit depth: all damage [J/m]
  initiation_time            the earlier of the two trackers' initiations [s]
]]

local analysis = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/analysis.lua")
local options = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/options.lua")

local dp    = lpm.param("dp", 2e-3)
local U     = lpm.param("U", 3.993)
local model = lpm.param("model", "plane_stress")
local t_end = lpm.param("t_end", 1000e-6)
-- Simulated seconds between checkpoints (none by default); restart=<out stem>.checkpoint.h5
-- continues a stopped run from the last one (docs/output.md).
local checkpoint_every = lpm.param("checkpoint_every")
local out   = lpm.param("out", "compact_tension.h5")
local speed_window = lpm.param("speed_window", 10e-6)  -- window of both tip speeds [s]
local path_spacing = lpm.param("path_spacing", 5 * dp)  -- vertex spacing of the path [m]

-- The reconstructed geometry [U], in one place [m].
local geometry = {
  size = 0.200, thickness = 0.025,
  slot_centre = 0.100, slot_half_width = 0.025, slot_bottom = 0.100, arc_radius = 0.025,
  face_ymin = 0.150, face_ymax = 0.200,   -- loaded (right) and supported (left) inner faces
}
local g = geometry
local t0 = 200e-6

local concrete = lpm.material{E = 36e9, nu = 0.18, rho = 2400, strength = 3.8e6, Gf = 65}
local three_d = model == "3d"
local box = three_d and {0, 0, 0, g.size, g.size, g.thickness} or {0, 0, g.size, g.size}
local body = lpm.body{lattice = three_d and "cubic" or "square", spacing = dp, box = box,
                      thickness = (not three_d) and g.thickness or nil, model = model,
                      material = concrete}

-- A tolerance of 1e-6 dp keeps a particle column that lies exactly on a face of the slot
-- (0.125 - 0.1 < 0.025 in floating point would remove it).
local tol = 1e-6 * dp
body:remove_particles(function(x, y)
  local dx = x - g.slot_centre
  return (math.abs(dx) < g.slot_half_width - tol and y > g.slot_bottom)
      or (dx * dx + (y - g.slot_bottom) ^ 2 < g.arc_radius ^ 2)
end)
local xr, xl = g.slot_centre + g.slot_half_width, g.slot_centre - g.slot_half_width
local in_faces = function(y) return y > g.face_ymin and y < g.face_ymax end
-- The first particle column of each leg's inner face (centres may sit exactly on the face).
local load = body:point_set(function(x, y) return x >= xr - 2 * tol and x < xr + dp - 2 * tol and in_faces(y) end)
local support = body:point_set(function(x, y) return x <= xl + 2 * tol and x > xl - dp + 2 * tol and in_faces(y) end)
local load_bc = body:velocity_bc(load, "x", lpm.ramp(U, t0))
body:fix(support, "x")

local sim = lpm.simulation(options.simulation{body = body, damage = true})
local arc_bottom = {g.slot_centre, g.slot_bottom - g.arc_radius, three_d and g.thickness / 2 or nil}
-- Each tracker sees only the ligament below the arc, on its side of the centre line, so
-- damage at the loaded and supported faces cannot make the tip jump.
local below_arc = arc_bottom[2] + dp
-- In 3D the cracks run through the 25 mm thickness: the tips are measured in the plane.
local left = sim:crack_tracker{name = "left", origin = arc_bottom,
  region = function(x, y) return x <= g.slot_centre and y < below_arc end,
  path_spacing = path_spacing, speed_window = speed_window, in_plane = three_d}
local right = sim:crack_tracker{name = "right", origin = arc_bottom,
  region = function(x, y) return x >= g.slot_centre and y < below_arc end,
  path_spacing = path_spacing, speed_window = speed_window, in_plane = three_d}
sim:reaction{name = "support", set = support, axis = "x"}
sim:output{file = out, every = 100e-6, fields = {"damage", "displacement", "stress"},
           checkpoint_every = checkpoint_every}

local rec_l, rec_r = analysis.recorder(), analysis.recorder()
-- st.P_stem, st.L_stem: the stem's resampled and Eq. 12 lengths at branching
local st = {peak_reaction = 0.0, peak_load = 0.0, t_branch = 0 / 0, r_branch = 0 / 0, max_crossings = 0}
local function record()
  analysis.record(rec_l, sim.time, left)
  analysis.record(rec_r, sim.time, right)
  st.peak_reaction = math.max(st.peak_reaction, math.abs(sim:reaction_value("support")))
  st.peak_load = math.max(st.peak_load, math.abs(sim:constraint_force(load_bc)))
end
record()
-- The records are persisted: a run continued from a checkpoint (restart=FILE) gets them back.
sim:persist("records", {left = rec_l, right = rec_r, state = st})
sim:on_step(math.max(1, math.floor(2e-6 / sim.dt + 0.5)), record)

local counter = analysis.crack_counter(sim, dp, arc_bottom, math.pi / 2, 5,
                                       three_d and g.thickness / 2 or nil)
local radii = {}
for r = math.max(5 * dp, 10e-3), 60e-3 + 1e-12, math.max(2 * dp, 5e-3) do radii[#radii + 1] = r end
local function count_cracks()
  local D = sim:get("damage")
  -- Branching is one crack turning into two outwards: count the circles crossed twice or
  -- more outside one crossed once (two ridges that merge further out are one crack).
  local once, twice, r_first = false, 0, nil
  for _, r in ipairs(radii) do
    local c = counter.crossings(D, r)
    st.max_crossings = math.max(st.max_crossings, c)
    if c == 1 then once = true end
    if c >= 2 and once then twice = twice + 1; r_first = r_first or r end
  end
  if twice >= 2 and st.t_branch ~= st.t_branch then
    st.t_branch, st.r_branch = sim.time, r_first
    st.P_stem = math.min(left:path_length(), right:path_length())
    st.L_stem = math.min(left:length(), right:length())
  end
end
sim:on_step(math.max(1, math.floor(5e-6 / sim.dt + 0.5)), count_cracks)

local stem = out:gsub("%.h5$", "")
analysis.run_with_pictures(sim, {125e-6, 250e-6, 500e-6, t_end}, t_end, stem, 4)
record()

count_cracks()
st.P_stem = st.P_stem or math.min(left:path_length(), right:path_length())
st.L_stem = st.L_stem or math.min(left:length(), right:length())
local e = sim:energy()
local balance = three_d and e.dissipated_balance / g.thickness or e.dissipated_balance_per_depth
sim:summary{
  U = U, model = model,
  branched = (st.t_branch == st.t_branch) and 1 or 0,
  branching_time = st.t_branch,
  branching_radius = st.r_branch,
  max_crossings = st.max_crossings,
  peak_reaction = st.peak_reaction,
  peak_load_force = st.peak_load,
  max_tip_speed = math.max(left:max_speed(), right:max_speed()),
  max_tip_speed_eq11 = math.max(analysis.max_speed(rec_l, speed_window), analysis.max_speed(rec_r, speed_window)),
  dissipated_energy = concrete.Gf * (left:path_length() + right:path_length() - st.P_stem),  -- J/m
  dissipated_energy_eq12 = concrete.Gf * (left:length() + right:length() - st.L_stem),       -- Eq. 12
  dissipated_energy_balance = balance,                                                       -- J/m
  initiation_time = math.min(left:initiation_time() or math.huge, right:initiation_time() or math.huge),
}
