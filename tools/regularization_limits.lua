--[[ The smallest l_ch/Dp for which the regularisation finds an H_S (docs/theory.md §5).

Below it even a brittle drop of the stress (H_S = 1000) dissipates more than G_f per unit
crack area in the band cell, and lpm.simulation refuses the material with both lengths. With
`isotropic` the limit measured is the one from which every orientation's cell has its own
root (below it, down to the axis limit, the orientations without one take the axis value:
sim.regularization_fallback names them).
Bisection (14 halvings of the log) on a concrete-like material (E = 32 GPa, G_f = 3 J/m²,
Dp = 1 mm) whose strength sets l_ch/Dp.

  lpm run tools/regularization_limits.lua model=plane_strain regularization=isotropic nu=0.2
]]
local model = lpm.param("model", "plane_stress")
local reg = lpm.param("regularization", "isotropic")
local nu = lpm.param("nu", 0.2)
local dp = 1e-3
local function try(slender)
  local E, Gf = 32e9, 3
  local m = lpm.material{E = E, nu = nu, rho = 2450, strength = math.sqrt(2 * Gf * E / (slender * dp)),
                         Gf = Gf}
  local body = lpm.body{lattice = model == "3d" and "cubic" or "square", spacing = dp,
                        box = model == "3d" and {0, 0, 0, 6 * dp, 6 * dp, 6 * dp} or {0, 0, 6 * dp, 6 * dp},
                        thickness = model ~= "3d" and 1e-3 or nil, model = model, material = m}
  local ok, err = pcall(lpm.simulation, {body = body, damage = true, regularization = reg})
  -- Only the refusal this measures counts as "no H_S"; any other error (a bad nu=, Ctrl-C)
  -- stops the bisection.
  if not ok and not tostring(err):find("too small for the lattice spacing", 1, true) then
    error(err, 0)
  end
  return ok and err.regularization_fallback == nil
end
local lo, hi = 0.05, 5
assert(not try(lo), "l_ch/Dp = 0.05 has an H_S: lower the bracket")
assert(try(hi), "l_ch/Dp = 5 has no H_S")
for _ = 1, 14 do
  local mid = math.sqrt(lo * hi)
  if try(mid) then hi = mid else lo = mid end
end
print(string.format("%s, %s, nu = %g: an H_S from l_ch/Dp = %.3f on (refused at %.3f)", model, reg,
                    nu, hi, lo))
