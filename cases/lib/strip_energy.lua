--[[ Energy a strip dissipates when pulled apart: a check of the damage regularisation.

A plane-stress strip 20 × 5 mm of the branching concrete (G_f = 3 J/m²) with a
one-particle notch at midlength is held at its left end and pulled slowly at its right
end (0.05 m/s, ramped over 20 µs) until it separates. The dissipated energy
W_ext − kinetic − strain at the end is compared with G_f × (width × thickness): Eqs. 6–8
promise a ratio of 1 when the damage band is l* wide.

  lpm run cases/lib/strip_energy.lua dp=0.5e-3 lstar_factor=1
  lpm run cases/lib/strip_energy.lua dp=0.25e-3 lstar_factor=3
]]
local dp = lpm.param("dp", 0.25e-3)
local L, W, t = 0.020, 0.005, 1e-3
local mat = lpm.material{E = 32e9, nu = 0.2, rho = 2450, strength = 4.5e6, Gf = 3}
local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, L, W}, thickness = t, model = "plane_stress", material = mat}
-- a one-particle notch at midlength on the lower edge fixes where the band forms
body:remove_particles(function(x, y) return math.abs(x - L / 2) < dp / 2 + 1e-12 and y < dp end)
local left = body:point_set(function(x, y) return x < dp end)
local right = body:point_set(function(x, y) return x > L - dp end)
body:fix(left, "x")
body:velocity_bc(right, "x", lpm.ramp(0.05, 20e-6))
local sim = lpm.simulation{body = body, damage = true, lstar_factor = lpm.param("lstar_factor", 1)}
sim:run{t_end = lpm.param("t_end", 400e-6)}
local e = sim:energy()
local D = sim:get("damage")
local n95, nd = 0, 0
for i = 1, #D do if D[i] >= 0.95 then n95 = n95 + 1 end; if D[i] > 0 then nd = nd + 1 end end
local diss = e.external_work - e.kinetic - e.strain
print(string.format("lstar_factor=%g dp=%g  W_ext=%.4e KE=%.3e SE=%.3e  dissipated=%.4e J  Gf*W*t=%.4e J  ratio=%.3f  particles D>=0.95: %d, D>0: %d, per column: %.2f",
  lpm.param("lstar_factor", 1), dp, e.external_work, e.kinetic, e.strain, diss, 3 * W * t, diss / (3 * W * t), n95, nd, n95 / (W / dp)))
