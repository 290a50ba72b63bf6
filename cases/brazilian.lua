--[[ The Brazilian test: a concrete disc split by two loads on short arcs (issue: a
mixed-mode criterion; docs/theory.md §11).

A 2D plane-stress disc of diameter 100 mm and thickness 1 mm is pressed across a diameter by
two loading strips: the particles within 2 Dp of the top and bottom of the disc and within
a half-width of 5 mm of the vertical diameter (arcs of about 11 degrees) move towards each
other at a velocity ramped over the first tenth of the run, over `t_load` (60 transit times
of the diameter: slow against its waves); they do not damage. The load P is the bottom
strip's constraint force. The splitting tensile strength of the elastic solution is
2 P / (pi D t): the tension across the loaded diameter is uniform there, so a material that
fails in tension at f_t splits along that diameter at 2 P_max / (pi D t) close to f_t
(ASTM C496; the strips' contact stresses raise it by a few percent for this width).

Material: concrete of E = 30 GPa, nu = 0.2, f_t = 3 MPa, G_f = 100 J/m^2; f_c = 30 MPa,
friction angle 30 degrees and G_c = 1.5e4 J/m^2 for damage_criterion = "mohr_coulomb".
Options: dp (1e-3), damage_criterion ("rankine" by default, or "mohr_coulomb"),
regularization, out.
Summary: peak_load [N], splitting_strength [Pa], splitting_over_ft, crack_offset_over_R (the
mean |x| over R of the fully damaged particles in the central half, |y| < R/2, where the
split starts; near the strips the crack may fork to the strips' edges), crack_extent_over_D
(the fully damaged particles' extent in y between the strips, over D).
The run ends with its reference table: the splitting strength within 15% of f_t and the crack
on the loaded diameter (offset below 0.1 R, extent above half the diameter).
]]
local lib = (debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "lib/"
local reference = dofile(lib .. "reference.lua")
local options = dofile(lib .. "options.lua")

local dp = lpm.param("dp", 1e-3)
local out = lpm.param("out", "brazilian.h5")
local R, t = 0.05, 1e-3
local E, ft = 30e9, 3e6
local criterion = lpm.param("damage_criterion", "rankine")
local concrete = lpm.material{E = E, nu = 0.2, rho = 2400, strength = options.strength(ft),
                              Gf = 100, compressive_strength = 30e6, friction_angle = 30,
                              Gc = 1.5e4}
local body = lpm.body{lattice = "square", spacing = dp, box = {-R, -R, R, R}, thickness = t,
                      model = "plane_stress", material = concrete}
body:remove_particles(function(x, y) return x * x + y * y > R * R end)
local half = 5e-3
local top = body:point_set(function(x, y) return math.abs(x) < half and y > 0 and x * x + y * y > (R - 2 * dp)^2 end)
local bottom = body:point_set(function(x, y) return math.abs(x) < half and y < 0 and x * x + y * y > (R - 2 * dp)^2 end)
body:no_damage(top)
body:no_damage(bottom)
local c = math.sqrt(E / 2400)
local t_load = lpm.param("t_load", 60 * 2 * R / c)
-- The diameter shortens by 12 f_t / E of it over t_load: past splitting (the strips' contact
-- zones take most of the shortening).
local v = 12 * ft / E * 2 * R / t_load
body:velocity_bc(top, "y", lpm.ramp(-v / 2, t_load / 10))
local pressed = body:velocity_bc(bottom, "y", lpm.ramp(v / 2, t_load / 10))
local fields = options.simulation{body = body, damage = true}
fields.damage_criterion = criterion
local sim = lpm.simulation(fields)
local strip = sim:reaction{name = "strip", velocity_bc = pressed}
sim:output{file = out, every = t_load / 20, series_every = t_load / 400,
           fields = {"damage", "displacement"}}
local peak = 0
-- The run stops once the load has fallen below half its peak: the disc has split.
sim:on_step(1, function(s)
  local p = math.abs(strip:value())
  peak = math.max(peak, p)
  if p < 0.5 * peak and peak > 0 then s:stop() end
end)
sim:run{t_end = t_load}

local D = sim:get("damage")
local X = sim:get("reference_position")
local n, sx, ylo, yhi = 0, 0, math.huge, -math.huge
for i = 1, #D do
  local x, y = X[2 * i - 1], X[2 * i]
  if D[i] > 0.99 and math.abs(y) < R - 4 * dp then
    ylo, yhi = math.min(ylo, y), math.max(yhi, y)
    if math.abs(y) < R / 2 then  -- the central half, where the split starts
      n = n + 1
      sx = sx + math.abs(x)
    end
  end
end
local offset = n > 0 and sx / n / R or 0 / 0
local extent = n > 0 and (yhi - ylo) / (2 * R) or 0 / 0
local strength = 2 * peak / (math.pi * 2 * R * t)
sim:summary{peak_load = peak, splitting_strength = strength, splitting_over_ft = strength / ft,
            crack_offset_over_R = offset, crack_extent_over_D = extent}
sim:snapshot{field = "damage", file = out:gsub("%.h5$", "") .. "_damage.png",
             title = string.format("Brazilian disc, %s: damage at the end", criterion)}
reference.report("brazilian", {
  {"splitting strength / f_t", strength / ft, "1 (2P/(pi D t) at f_t)", 0.85, 1.15},
  {"crack offset from the diameter / R", offset, "0 (on the loaded diameter)", nil, 0.1},
  {"crack extent / D", extent, "across the disc", 0.5, nil},
})
