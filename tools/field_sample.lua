-- One random strength field on a box of cells, written to a run file's /particles/strength
-- (tools/random_fields.py reads it). Parameters: dim (2 or 3), n (cells per axis), l
-- (correlation length in cells), kernel, marginal, cov, seed, out.
local dim = lpm.param("dim", 2)
local n = lpm.param("n", 64)
local dp = 1e-3
local f = lpm.random_field{mean = 1e6, cov = lpm.param("cov", 0.1),
                           marginal = lpm.param("marginal", "normal"),
                           kernel = lpm.param("kernel", "gaussian"),
                           correlation_length = lpm.param("l", 4) * dp,
                           seed = lpm.param("seed", 1)}
local m = lpm.material{E = 32e9, nu = 0.2, rho = 2450, strength = f, Gf = 3}
local box = dim == 2 and {0, 0, n * dp, n * dp} or {0, 0, 0, n * dp, n * dp, n * dp}
local body = lpm.body{lattice = dim == 2 and "square" or "cubic", spacing = dp, box = box,
                      model = dim == 2 and "plane_stress" or "3d", material = m}
local sim = lpm.simulation{body = body, damage = false}
sim:output{file = lpm.param("out", "field.h5"), every = 1}
