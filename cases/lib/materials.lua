-- The four benchmark materials (paper Section 3), for the strip checks of the damage law's
-- regularisation (strip_energy.lua, stable_strip.lua). l_ch = 2 G_f E / sigma_U^2.
--   kw: Kalthoff–Winkler steel (l_ch 2.33 mm); branching: dynamic-branching concrete
--   (9.48 mm); john_shah: John–Shah concrete (19.25 mm); ct: compact-tension concrete (324 mm).
local M = {
  kw        = {E = 190e9, nu = 0.3,  rho = 8000, strength = 1.9e9, Gf = 22130},
  branching = {E = 32e9,  nu = 0.2,  rho = 2450, strength = 4.5e6, Gf = 3},
  john_shah = {E = 28e9,  nu = 0.2,  rho = 2400, strength = 8e6,   Gf = 22},
  ct        = {E = 36e9,  nu = 0.18, rho = 2400, strength = 3.8e6, Gf = 65},
}

-- The material named by the script's `material=` parameter (default `default`).
function M.from_param(default)
  local name = lpm.param("material", default)
  local m = M[name]
  if type(m) ~= "table" then
    error("material=" .. tostring(name) .. ": expected kw, branching, john_shah or ct", 2)
  end
  return name, m
end

return M
