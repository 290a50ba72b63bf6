--[[ Uniaxial compression of a concrete prism between frictionless platens (issue: a
mixed-mode criterion; docs/theory.md §11).

A 2D plane-stress prism, 50 mm wide and 100 mm tall, is pressed by its end rows: the top two
rows move down and the bottom two up at a velocity ramped over the first tenth of the run,
free to slide sideways (frictionless platens, prescribed velocities: no contact), until the
strain reaches twice f_c / E over `t_load` (40 transit times of the prism: slow against its
waves). The platen rows do not damage. The stress is the bottom platen's constraint force
over the prism's width and thickness.

Material: concrete of E = 30 GPa, nu = 0.2, f_t = 3 MPa, G_f = 100 J/m^2; with
damage_criterion = "mohr_coulomb" (the default here) also f_c = 30 MPa, friction angle 30
degrees and G_c = 1.5e4 J/m^2, the compressive-shear fracture energy (of the order of the
values reported for concrete in compression, 10-50 N/mm; an assumption, not a benchmark).
With damage_criterion=rankine no principal stress is tensile in uniaxial compression, and
the prism does not fail: the comparison shows what the criterion adds.

Options: dp (1e-3), damage_criterion (mohr_coulomb), regularization, out.
Summary: peak_stress [Pa] (compression positive), peak_over_fc, damaged_fraction (D > 0.5 at
the end), band_angle_deg (the angle from the horizontal of the principal axis of the fully damaged
particles in the upper left quarter: one arm of an X of shear bands; 90 a vertical split),
strain_at_peak.
The run ends with its reference table: the peak within 10% of f_c, and an inclined band
(30-80 degrees from the horizontal), not a vertical split.
]]
local lib = (debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/"
local reference = dofile(lib .. "reference.lua")
local options = dofile(lib .. "options.lua")

local dp = lpm.param("dp", 1e-3)
local out = lpm.param("out", "compression.h5")
local W, H, t = 0.05, 0.1, 1e-3
local E, fc = 30e9, 30e6
local criterion = lpm.param("damage_criterion", "mohr_coulomb")
local concrete = lpm.material{E = E, nu = 0.2, rho = 2400, strength = options.strength(3e6),
                              Gf = 100, compressive_strength = fc, friction_angle = 30,
                              Gc = 1.5e4}
local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, W, H}, thickness = t,
                      model = "plane_stress", material = concrete}
local top = body:point_set(function(x, y) return y > H - 2 * dp end)
local bottom = body:point_set(function(x, y) return y < 2 * dp end)
body:no_damage(top)
body:no_damage(bottom)
local c = math.sqrt(E / 2400)
local t_load = lpm.param("t_load", 40 * H / c)
local v = 2 * fc / E * H / t_load  -- twice f_c / E of strain over t_load
body:velocity_bc(top, "y", lpm.ramp(-v / 2, t_load / 10))
local pressed = body:velocity_bc(bottom, "y", lpm.ramp(v / 2, t_load / 10))
local fields = options.simulation{body = body, damage = true}
fields.damage_criterion = criterion
local sim = lpm.simulation(fields)
local platen = sim:reaction{name = "platen", velocity_bc = pressed}
sim:output{file = out, every = t_load / 20, series_every = t_load / 400,
           fields = {"damage", "displacement"}}
local peak, strain_at_peak = 0, 0
sim:on_step(1, function(s)
  local stress = math.abs(platen:value()) / (W * t)  -- compression positive
  if stress > peak then
    peak = stress
    local ramp_time = t_load / 10
    local tt = s.time
    local shortening = tt < ramp_time and v * tt * tt / (2 * ramp_time) or v * (tt - ramp_time / 2)
    strain_at_peak = shortening / H
  end
end)
sim:run{t_end = t_load}

-- Where the prism failed: the principal axis of the fully damaged particles in the upper
-- left quarter (one arm of an X of shear bands; a vertical split reads 90).
local D = sim:get("damage")
local X = sim:get("reference_position")
local function in_quarter(i)
  return D[i] > 0.99 and X[2 * i - 1] < W / 2 and X[2 * i] > H / 2
end
local n, mx, my = 0, 0, 0
for i = 1, #D do
  if in_quarter(i) then n = n + 1; mx = mx + X[2 * i - 1]; my = my + X[2 * i] end
end
local angle = 0 / 0
if n > 2 then
  mx, my = mx / n, my / n
  local sxx, syy, sxy = 0, 0, 0
  for i = 1, #D do
    if in_quarter(i) then
      local dx, dy = X[2 * i - 1] - mx, X[2 * i] - my
      sxx, syy, sxy = sxx + dx * dx, syy + dy * dy, sxy + dx * dy
    end
  end
  angle = math.abs(math.deg(0.5 * math.atan(2 * sxy, sxx - syy)))
end
local damaged = 0
for i = 1, #D do if D[i] > 0.5 then damaged = damaged + 1 end end
sim:summary{peak_stress = peak, peak_over_fc = peak / fc, strain_at_peak = strain_at_peak,
            damaged_fraction = damaged / #D, band_angle_deg = angle}
sim:snapshot{field = "damage", file = out:gsub("%.h5$", "") .. "_damage.png",
             title = string.format("compression, %s: damage at the end", criterion)}
reference.report("compression", {
  {"peak stress / f_c", peak / fc, "1 (the material's f_c)", 0.9, 1.1},
  {"band angle from horizontal [deg]", angle, "inclined (shear bands), not 90 (splitting)", 30, 80},
})
