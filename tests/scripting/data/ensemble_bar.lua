-- A small bar with a random strength field, pulled: the reduced ensemble of
-- tests/scripting/test_ensemble.cpp. Its summary: the weakest particle's strength and the
-- mean strength, which the seed moves.
local f = lpm.random_field{mean = 3e6, cov = 0.1, marginal = "lognormal",
                           correlation_length = 2e-3, seed = lpm.param("seed", 1)}
local m = lpm.material{E = 32e9, nu = 0.2, rho = 2450, strength = f, Gf = 3}
local b = lpm.body{lattice = "square", spacing = 1e-3, box = {0, 0, 0.01, 0.02},
                   model = "plane_stress", material = m}
local top = b:point_set(function(x, y) return y > 0.018 end)
b:velocity_bc(top, "y", 0.1)
b:fix(b:point_set(function(x, y) return y < 0.002 end), "y")
local sim = lpm.simulation{body = b, regularization = "energy"}
sim:output{file = lpm.param("out", "bar.h5"), every = 1}
sim:run{t_end = 20e-6}
local s = sim:get("strength")
local lo, sum = math.huge, 0
for i = 1, #s do lo = math.min(lo, s[i]); sum = sum + s[i] end
sim:summary{weakest = lo, mean_strength = sum / #s}
