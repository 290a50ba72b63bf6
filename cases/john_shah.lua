--[[ John–Shah three-point bending under impact, with an off-centre notch.

Problem. A concrete beam 228.6 × 76.2 mm on supports at midspan ± 101.6 mm (span
203.2 mm) is hit at the top midspan. A notch of depth 19.05 mm (a/d = 0.25) is cut from
the bottom edge at x = midspan + γ · 101.6 mm. For small γ the crack starts at the notch
tip; above a transition γ_t it starts at the midspan instead. John & Shah measured
γ_t ≈ 0.77; the paper's LPM gives 0.76.

Sources. Paper Section 3.3 (material, Dp = 1 mm, the ramp t0 = 196 µs, v0 = 60 mm/s,
remove-bond notch, γ_t); docs/benchmarks.md §3 (geometry and supports from
the DevasmitDutta input [C]; notch depth and beam thickness [U]).

Model. Plane stress, square lattice of spacing dp. The lattice rounds each side to a whole
number of cells (229 × 76 cells at 1 mm). Supports: the bottom particle nearest to each
support point — left pinned (x and y fixed), right roller (y fixed). Load: the top-row
particles within dp of the midspan move down with the Eq. 19 ramp. The notch is a
remove-bond cut along a vertical segment from the bottom edge; its x is moved to the
nearest cell boundary so that the cut passes between particle columns (a cut through a
column of particle centres would cut nothing).

Sample runs.
  lpm run cases/john_shah.lua gamma=0.5
  lpm run cases/john_shah.lua gamma=0.875 t_end=3000e-6
  lpm run cases/john_shah.lua sweep=1 out=js_sweep.h5     -- γ sweep, finds γ_t

Expected: crack from the notch for γ < γ_t, from the midspan for γ > γ_t, γ_t within
0.70–0.80; initial crack angles from the vertical about 22° (γ = 0.5) and 30° (γ = 0.72)
(LEFM); the peak force grows with γ and levels off for γ ≥ 0.77.

Crack origin. Two trackers: one from the notch tip, one from the bottom midspan, each in
its own half of the beam (split halfway between them). The origin is the one whose crack
first reaches 40% of the beam depth (`origin_depth`).

Measures. Crack lengths are the trackers' resampled paths (tracker:path_length(), vertices
`path_spacing` apart: hops across a band a few particles wide add at most sqrt(s² + w²) − s
per vertex) next to the paper's Eq. 12 paths (tracker:length()); tip speeds are the
least-squares speeds of the path over `speed_window` (tracker:max_speed()) next to Eq. 11
over that window; the energy balance W_ext − K − U needs no tracker.

Summary:
  gamma, notch_x               the notch offset and the notch's x [m]
  crack_origin                 "notch", "midspan" or "none"
  crack_angle_deg              initial angle from the vertical over the first
                               `angle_length` = 15 mm of the notch crack [°]
  peak_force                   N per metre of thickness; peak_force_thickness [N] for the
                               50.8 mm thickness [U]
  notch_crack_length, midspan_crack_length            Eq. 12 paths [m]
  notch_crack_path_length, midspan_crack_path_length  resampled paths [m]
  dissipated_energy            G_f × the sum of the two resampled paths [J/m]
  dissipated_energy_eq12       G_f × the sum of the two Eq. 12 paths [J/m]
  dissipated_energy_balance    (W_ext − K − U) per unit depth: all damage [J/m]
  max_tip_speed                largest fitted speed of either tracker [m/s]
  max_tip_speed_eq11           largest Eq. 11 speed over speed_window [m/s]
In a sweep, gamma_t (printed and in the CSV file).
]]

local analysis = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/analysis.lua")
local options = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/options.lua")

local dp     = lpm.param("dp", 1e-3)
local t_end  = lpm.param("t_end", 2500e-6)
local out    = lpm.param("out", "john_shah.h5")
local gamma  = lpm.param("gamma", 0.5)
local sweep  = lpm.param("sweep", 0)
-- Simulated seconds between checkpoints (none by default); restart=<out stem>.checkpoint.h5
-- continues a stopped run from the last one (docs/output.md).
local checkpoint_every = lpm.param("checkpoint_every")
local origin_depth = lpm.param("origin_depth", 0.4)
local angle_length = lpm.param("angle_length", 15e-3)
local speed_window = lpm.param("speed_window", 10e-6)  -- window of both tip speeds [s]
local path_spacing = lpm.param("path_spacing", 5 * dp)  -- vertex spacing of the path [m]

local L, H = 0.2286, 0.0762
local mid, half_span = L / 2, 0.1016
local notch_depth = 0.01905
local thickness = 0.0508
local v0, t0 = 0.060, 196e-6

local concrete = lpm.material{E = 28e9, nu = 0.2, rho = 2400, strength = 8e6, Gf = 22}

-- One run at notch offset g; returns its summary table.
local function run_case(g, file, pictures)
  local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, L, H},
                        thickness = thickness, model = "plane_stress", material = concrete}
  local xn = math.floor((mid + g * half_span) / dp + 0.5) * dp   -- a cell boundary
  body:precrack{from = {xn, 0}, to = {xn, notch_depth}}

  local function nearest_bottom(xs)
    local col = math.floor(xs / dp)
    return function(x, y) return y < dp and math.floor(x / dp) == col end
  end
  local left = body:point_set(nearest_bottom(mid - half_span))
  local right = body:point_set(nearest_bottom(mid + half_span))
  body:fix(left, "x"); body:fix(left, "y")
  body:fix(right, "y")
  local load = body:point_set(function(x, y) return y > H - dp and math.abs(x - mid) < dp end)
  local load_bc = body:velocity_bc(load, "y", lpm.ramp(-v0, t0))

  local sim = lpm.simulation(options.simulation{body = body, damage = true})
  local split = 0.5 * (xn + mid)
  local notch_tr = sim:crack_tracker{name = "notch", origin = {xn, notch_depth},
    region = function(x, y) if xn > mid then return x > split else return x < split end end,
    path_spacing = path_spacing, speed_window = speed_window}
  local mid_tr = sim:crack_tracker{name = "midspan", origin = {mid, 0},
    region = function(x, y) if xn > mid then return x <= split else return x >= split end end,
    path_spacing = path_spacing, speed_window = speed_window}
  sim:output{file = file, every = 250e-6, fields = {"damage", "displacement", "stress"},
             checkpoint_every = checkpoint_every}

  local rec_n, rec_m = analysis.recorder(), analysis.recorder()
  local force = { t = {}, f = {}, u = {} }
  local st = {peak = 0.0}  -- st.first: where the crack started
  local function record()
    analysis.record(rec_n, sim.time, notch_tr)
    analysis.record(rec_m, sim.time, mid_tr)
    local f = -sim:constraint_force(load_bc)     -- load on the beam, downward positive
    st.peak = math.max(st.peak, f)
    if not st.first then
      if notch_tr:distance() >= origin_depth * H then st.first = "notch"
      elseif mid_tr:distance() >= origin_depth * H then st.first = "midspan" end
    end
  end
  -- The records are persisted: a run continued from a checkpoint (restart=FILE) gets them back.
  sim:persist("records", {notch = rec_n, midspan = rec_m, state = st})
  sim:on_step(math.max(1, math.floor(2e-6 / sim.dt + 0.5)), record)
  if pictures then
    analysis.run_with_pictures(sim, {t_end / 2, t_end}, t_end, (file:gsub("%.h5$", "")), 4)
  else
    sim:run{t_end = t_end}
  end
  record()

  local angle = 0 / 0
  for i = 1, #rec_n.t do
    local dx, dy = rec_n.x[i] - xn, rec_n.y[i] - notch_depth
    if math.sqrt(dx * dx + dy * dy) >= angle_length then
      angle = math.deg(math.atan(math.abs(dx), dy)); break
    end
  end
  local s = {
    gamma = g, notch_x = xn,
    crack_origin = st.first or "none",
    crack_angle_deg = angle,
    peak_force = st.peak / thickness,       -- N per metre of thickness
    peak_force_thickness = st.peak,          -- N, for the 50.8 mm beam [U]
    notch_crack_length = notch_tr:length(), midspan_crack_length = mid_tr:length(),
    notch_crack_path_length = notch_tr:path_length(),
    midspan_crack_path_length = mid_tr:path_length(),
    dissipated_energy = concrete.Gf * (notch_tr:path_length() + mid_tr:path_length()),  -- J/m
    dissipated_energy_eq12 = concrete.Gf * (notch_tr:length() + mid_tr:length()),       -- Eq. 12
    dissipated_energy_balance = sim:energy().dissipated_balance_per_depth,              -- J/m
    max_tip_speed = math.max(notch_tr:max_speed(), mid_tr:max_speed()),
    max_tip_speed_eq11 = math.max(analysis.max_speed(rec_n, speed_window),
                                  analysis.max_speed(rec_m, speed_window)),
  }
  sim:summary(s)
  return s
end

if sweep == 0 then
  run_case(gamma, out, true)
else
  -- γ sweep: coarse grid, then bisection of the transition between the last "notch" and
  -- the first "midspan" γ.
  local stem = out:gsub("%.h5$", "")
  local results = {}
  local function at(g)
    local s = run_case(g, string.format("%s_g%.4f.h5", stem, g), false)
    results[#results + 1] = s
    print(string.format("gamma = %.4f: crack from the %s, peak force %.1f N/m", g, s.crack_origin, s.peak_force))
    return s.crack_origin
  end
  local lo, hi = nil, nil
  for _, g in ipairs{0.5, 0.6, 0.7, 0.75, 0.8, 0.875} do
    local o = at(g)
    if o == "notch" then lo = g elseif o == "midspan" and lo and not hi then hi = g end
  end
  if lo and hi then
    for _ = 1, lpm.param("bisections", 2) do
      local g = 0.5 * (lo + hi)
      if at(g) == "notch" then lo = g else hi = g end
    end
  end
  local gt = (lo and hi) and 0.5 * (lo + hi) or 0 / 0
  print(string.format("gamma_t = %.4f (between %s and %s)", gt, tostring(lo), tostring(hi)))
  if lpm.rank == 0 then  -- under mpirun, one process writes the table (plain Lua only here)
    local f = io.open(stem .. "_sweep.csv", "w")
    f:write("gamma,crack_origin,crack_angle_deg,peak_force_N_per_m\n")
    table.sort(results, function(a, b) return a.gamma < b.gamma end)
    for _, s in ipairs(results) do
      f:write(string.format("%.4f,%s,%.2f,%.3f\n", s.gamma, s.crack_origin, s.crack_angle_deg, s.peak_force))
    end
    f:write(string.format("# gamma_t,%.4f\n", gt))
    f:close()
  end
end
