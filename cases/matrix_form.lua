--[[
Matrix form: a bar in uniaxial tension solved statically, its stable time step and modes,
and its operators exported (docs/lua-api.md, "Matrix form"; docs/verification.md).

  lpm run cases/matrix_form.lua [nx=40] [ny=9] [nu=0.3333333333333333] [out=matrix_form.h5]

Bar: plane stress, E = 32 GPa, Dp = 1 mm, t = 10 mm, nx x ny particles. The two left layers
are held along x, the centre particle of the first column along y (lateral contraction
free); the right column carries a traction sigma = 1 MPa along x.

Closed form: the interior is uniaxial, eps_yy = -nu eps_xx, and the bar carries
F = E eps t (W - c Dp): the lattice's surface rows are softer than the continuum by c
spacings (c = 1/4 exactly at nu = 1/3, docs/verification.md §3), so the interior strain is
sigma/E x W/(W - c Dp), not sigma/E. The held end takes the whole applied force.
]]
local nx = lpm.param("nx", 40)
local ny = lpm.param("ny", 9)
local nu = lpm.param("nu", 1 / 3)
local out = lpm.param("out", "matrix_form.h5")
local dp, t, E, sigma = 1e-3, 0.01, 32e9, 1e6

local mat = lpm.material{E = E, nu = nu, rho = 2450}
local body = lpm.body{lattice = "square", spacing = dp, box = {0, 0, nx * dp, ny * dp},
                      thickness = t, model = "plane_stress", material = mat}
local left = body:point_set(function(x, y) return x < 2 * dp end)
local right = body:point_set(function(x, y) return x > (nx - 1) * dp end)
local pin = body:point_set(function(x, y)
  return x < dp and math.abs(y - (ny // 2 + 0.5) * dp) < 0.1 * dp
end)
local sim = lpm.simulation{body = body}

local r = sim:solve_static{
  displacements = {{set = left, axis = "x", value = 0, name = "left"},
                   {set = pin, axis = "y", value = 0}},
  tractions = {{set = right, axis = "x", value = sigma, name = "pull"}}}

-- Strains at the centre by central differences (particles numbered x fastest).
local u = sim:get("displacement")
local function at(i, j) return j * nx + i + 1 end
local i, j = nx // 2, ny // 2
local exx = (u[2 * at(i + 1, j) - 1] - u[2 * at(i - 1, j) - 1]) / (2 * dp)
local eyy = (u[2 * at(i, j + 2)] - u[2 * at(i, j - 2)]) / (4 * dp)
print(string.format("applied %.6g N, reaction at the held end %.6g N", r.applied.pull,
                    r.reactions.left))
print(string.format("centre strain %.6e = sigma/E x %.6f; surface deficit c = %.5f spacings",
                    exx, exx / (sigma / E), ny - ny * sigma / (E * exx)))
print(string.format("Poisson ratio at the centre %.6f (nu = %.6f)", -eyy / exx, nu))

-- The matrix form agrees with the time step's force: K u = -F(u).
local Ku = sim:operator("K"):apply(u)
local F = sim:get("force")
local diff, scale = 0, 0
for k = 1, #F do
  diff = math.max(diff, math.abs(Ku[k] + F[k]))
  scale = math.max(scale, math.abs(F[k]))
end
print(string.format("max |K u + F| / max |F| = %.2e", diff / scale))

local limit = sim:stable_dt()
local modes = sim:modes{count = 6}
print(string.format("dt = 0.8 Dp/c = %.4e s, stable limit 2/omega_max = %.4e s (ratio %.3f)",
                    sim.dt, limit, sim.dt / limit))
print(string.format("%d zero modes; lowest elastic frequency %.4g Hz (%s)", modes.zero_modes,
                    modes.frequencies[modes.zero_modes + 1], modes.method))

local files = sim:export_operators(out)
sim:summary{
  reaction = r.reactions.left, applied = r.applied.pull, strain_ratio = exx / (sigma / E),
  poisson = -eyy / exx, dt_over_limit = sim.dt / limit, zero_modes = modes.zero_modes,
  operators = files[1],
}
