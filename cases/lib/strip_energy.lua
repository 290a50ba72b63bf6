--[[ Energy a strip dissipates when pulled apart: a check of the damage regularisation.

A plane-stress strip of one of the four benchmark materials (`material=`, default the
branching concrete) with a one-particle notch at midlength on its lower edge is held at its
left end and pulled slowly at its right end until it separates. The dissipated energy
W_ext − kinetic − strain at the end is compared with G_f × (width × thickness): Eqs. 6–8
promise a ratio of 1 when the damage band is l* wide (one particle column for l* = Dp).

  material    E [GPa]  nu    rho   sigma_U [MPa]  G_f [J/m²]  l_ch = 2 G_f E/sigma_U² [mm]
  kw            190    0.3   8000     1900         22130          2.33
  branching      32    0.2   2450        4.5           3          9.48
  john_shah      28    0.2   2400        8            22         19.25
  ct             36    0.18  2400        3.8          65        324

Size. The strip is L × W with L = max(2.1 l_ch, 20 Dp) along the pull and
W = max(0.53 l_ch, 10 Dp) across it (the branching concrete: 19.9 × 5.0 mm), so
the band (a few particles, l* < l_ch) is well inside the strip; `L=` and `W=` override.
The stored elastic energy at the peak is (L / l_ch) G_f W t: for L > (l_ch + l*) / 2 the
strip snaps back and part of it is left as vibration (kinetic + strain energy at the end, which
the balance subtracts; printed as KE/diss and SE/diss).

Pull. v = rate × ε_U c / 10 (c = sqrt(E/ρ): ten wave transits of the strip to reach the
peak; the branching concrete: 0.05 m/s), ramped over 4 L/c, until the right end has moved
ε_U L + 30 G_f/σ_U (the exponential tail is then spent). `rate=0.5` halves the pull rate
(and doubles the run time); the ratio should not move.

Eq. 8 bookkeeping. Each damaged particle I is given the energy density the 1D law of
Eqs. 5–8 dissipates on its way to D_I (secant unloading):
  w(x) = ½ E ε_U² (1 − x e^{−2H_S(x−1)}) + E ε_U²/(2 H_S) (1 − e^{−2H_S(x−1)}),
x = σ^t/σ_U from D_I by Eq. 5, w → g_f = G_f/l* as D → 1. `pred` = Σ w_I Dp² t is what the
law promises for the damage field at the end; pred / (G_f W t) = (fully damaged
particles per column) × Dp/l* + the partly damaged share, so a ratio of 1 needs
l*/Dp damaged particles per column. `partial` is the share of pred in particles with
0 < D < 0.95; `diss/pred` checks the bookkeeping against the energy balance.

  lpm run cases/lib/strip_energy.lua dp=0.5e-3 lstar_factor=1
  lpm run cases/lib/strip_energy.lua material=kw dp=0.25e-3 lstar_factor=3 rate=0.5
  lpm run cases/lib/strip_energy.lua material=john_shah dp=1e-3 profile=1
]]
local materials = dofile((debug.getinfo(1, "S").source:match("^@(.*[/\\])") or "") .. "materials.lua")
local name, m = materials.from_param("branching")

local dp = lpm.param("dp", 0.25e-3)
local lstar_factor = lpm.param("lstar_factor", 1)
local lch = 2 * m.Gf * m.E / m.strength ^ 2
local L = lpm.param("L", math.max(2.1 * lch, 20 * dp))
local W = lpm.param("W", math.max(0.53 * lch, 10 * dp))
local t = 1e-3
local c = math.sqrt(m.E / m.rho)
local epsU = m.strength / m.E
local v = lpm.param("rate", 1) * epsU * c / 10
local u_end = epsU * L + 30 * m.Gf / m.strength
local t_end = lpm.param("t_end", u_end / v)

local mat = lpm.material(m)
local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, L, W}, thickness = t, model = "plane_stress", material = mat}
-- a one-particle notch at midlength on the lower edge fixes where the band forms
body:remove_particles(function(x, y) return math.abs(x - L / 2) < dp / 2 + 1e-12 and y < dp end)
local left = body:point_set(function(x, y) return x < dp end)
local right = body:point_set(function(x, y) return x > L - dp end)
body:fix(left, "x")
body:velocity_bc(right, "x", lpm.ramp(v, 4 * L / c))
-- l* = lstar_factor × Dp (Eq. 10): the bookkeeping below needs it.
local sim = lpm.simulation{body = body, damage = true, regularization = "paper", lstar_factor = lstar_factor}
sim:run{t_end = t_end}
local e = sim:energy()
local D = sim:get("damage")
local X = sim:get("reference_position")

-- Eq. 8 bookkeeping (see above)
local Ht = m.strength ^ 2 / (2 * m.Gf * m.E)
local lstar = lstar_factor * dp
local HS = Ht * lstar / (1 - Ht * lstar)
local function damage_of(x) return 1 - math.exp(-2 * HS * (x - 1)) / x end
local function w_of(x)
  local ex = math.exp(-2 * HS * (x - 1))
  return 0.5 * m.E * epsU ^ 2 * (1 - x * ex) + m.E * epsU ^ 2 / (2 * HS) * (1 - ex)
end
local gf = m.Gf / lstar
local function w_of_damage(d)
  if d >= 1 - 1e-14 then return gf end
  local lo, hi = 1, 2
  while damage_of(hi) < d do hi = hi * 2 end
  for _ = 1, 100 do
    local mid = 0.5 * (lo + hi)
    if damage_of(mid) < d then lo = mid else hi = mid end
  end
  return w_of(hi)
end

local n95, nd, pred_band, pred_part = 0, 0, 0, 0
local cols, rows = {}, {}
for i = 1, #D do
  if D[i] > 0 then
    nd = nd + 1
    local wi = w_of_damage(D[i]) * dp * dp * t
    local col = math.floor(X[2 * i - 1] / dp + 0.5)
    cols[col] = cols[col] or {0, 0}
    local row = math.floor(X[2 * i] / dp + 0.5)
    if D[i] < 0.95 then rows[row] = (rows[row] or 0) + 1 end
    if D[i] >= 0.95 then
      n95 = n95 + 1; pred_band = pred_band + wi; cols[col][1] = cols[col][1] + 1
    else
      pred_part = pred_part + wi; cols[col][2] = cols[col][2] + 1
    end
  end
end
local pred = pred_band + pred_part
local diss = e.external_work - e.kinetic - e.strain
local ref = m.Gf * W * t
print(string.format("lstar_factor=%g dp=%g  W_ext=%.4e KE=%.3e SE=%.3e  dissipated=%.4e J  Gf*W*t=%.4e J  ratio=%.3f  particles D>=0.95: %d, D>0: %d, per column: %.2f",
  lstar_factor, dp, e.external_work, e.kinetic, e.strain, diss, ref, diss / ref, n95, nd, n95 / (W / dp)))
print(string.format("material=%s L=%.4g mm W=%.4g mm l_ch=%.4g mm l*=%.4g mm  v=%.4g m/s t_end=%.4g us  KE/diss=%.3g SE/diss=%.3g  pred=%.3f partial=%.3f diss/pred=%.3f",
  name, L * 1e3, W * 1e3, lch * 1e3, lstar * 1e3, v, t_end * 1e6, e.kinetic / diss, e.strain / diss,
  pred / ref, pred_part / math.max(pred, 1e-300), diss / math.max(pred, 1e-300)))
if lpm.param("profile", 0) ~= 0 then
  local keys = {}
  for k in pairs(cols) do keys[#keys + 1] = k end
  table.sort(keys)
  local parts = {}
  for _, k in ipairs(keys) do
    parts[#parts + 1] = string.format("x=%.3g:%d/%d", k * dp * 1e3, cols[k][1], cols[k][2])
  end
  print("columns (x mm: D>=0.95 / 0<D<0.95): " .. table.concat(parts, " "))
  keys, parts = {}, {}
  for k in pairs(rows) do keys[#keys + 1] = k end
  table.sort(keys)
  for _, k in ipairs(keys) do parts[#parts + 1] = string.format("y=%.3g:%d", k * dp * 1e3, rows[k]) end
  print("rows (y mm: 0<D<0.95): " .. table.concat(parts, " "))
end
