-- The spectral stable step 2/omega_max (sim:stable_dt) against the paper's dt < 0.8 Dp/c
-- (Eq. 15, c the longitudinal speed of the plane state) for the four benchmark materials,
-- printed as the Markdown table of docs/verification.md ("Stable time step of the
-- benchmarks").
--
--   build/lpm run tools/stable_dt_table.lua [n=60] [dp=1e-3] [iterations=300]
--
-- A free n x n square block of spacing dp. Both steps scale with dp exactly, so the ratio
-- does not depend on it; it depends on the block only through its surface, weakly (n= shows).
-- 300 Lanczos steps resolve omega_max^2 to ~1e-6 (docs/verification.md §2; 80, the default,
-- to ~2.5e-4).
local n = lpm.param("n", 60)
local dp = lpm.param("dp", 1e-3)
local iterations = lpm.param("iterations", 300)

local materials = {
  {"Kalthoff-Winkler steel", {E = 190e9, nu = 0.3, rho = 8000}},
  {"crack branching", {E = 32e9, nu = 0.2, rho = 2450}},
  {"John-Shah", {E = 28e9, nu = 0.2, rho = 2400}},
  {"compact tension", {E = 36e9, nu = 0.18, rho = 2400}},
}

print(string.format("free %d x %d block, Dp = %g m, %d Lanczos steps", n, n, dp, iterations))
print()
print("| material | model | c [m/s] | 0.8 Dp/c [s] | 2/ω_max [s] | 0.8 Dp/c ÷ 2/ω_max | 2/ω_max ÷ (Dp/c) |")
print("|---|---|---|---|---|---|---|")
for _, entry in ipairs(materials) do
  local name, constants = entry[1], entry[2]
  local material = lpm.material(constants)
  for _, model in ipairs{"plane_stress", "plane_strain"} do
    local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, n * dp, n * dp},
                          model = model, material = material}
    local sim = lpm.simulation{body = body}  -- default dt = 0.8 Dp / c
    local c = lpm.wave_speeds(material, model).longitudinal
    local paper = 0.8 * dp / c
    assert(math.abs(sim.dt / paper - 1) < 1e-12, "the default dt is not 0.8 Dp/c")
    local limit = sim:stable_dt(iterations)
    print(string.format("| %s | %s | %.0f | %.4e | %.4e | %.4f | %.4f |", name,
                        model:gsub("_", " "), c, paper, limit, paper / limit, limit / (dp / c)))
  end
end
