--[[ The step's wall time on this machine by body size, for the thread default (docs/threads.md).

A square plate (2D, plane stress) or a cube (3D) of the branching concrete with damage on,
its bottom held and its top pulled at 1 m/s so that waves cross it, runs `steps` steps for
each size; the step's wall time is the sum of its phases (sim:profile), set-up left out.
Run it once per thread count (lpm --threads N); tools/bench_threads.sh does, in turns.

  lpm --threads 1 -q run tools/thread_crossover.lua dim=2 sizes=2e3,1e4,5e4 steps=400

Prints one line per size: dim, particles, the threads its steps ran on (sim.threads),
microseconds per step.
]]
local dim = lpm.param("dim", 2)
local sizes_text = lpm.param("sizes", "1e3,3e3,1e4,3e4,1e5")
local steps = lpm.param("steps", 400)
local dp = 1e-3
local material = lpm.material{E = 32e9, nu = 0.2, rho = 2450, strength = 4.5e6, Gf = 3}
for size in tostring(sizes_text):gmatch("[^,]+") do
  local n = math.max(4, math.floor((tonumber(size)) ^ (1 / dim) + 0.5))
  local L = n * dp
  local body = lpm.body{lattice = dim == 3 and "cubic" or "square", spacing = dp,
                        box = dim == 3 and {0, 0, 0, L, L, L} or {0, 0, L, L},
                        thickness = dim == 2 and dp or nil,
                        model = dim == 3 and "3d" or "plane_stress", material = material}
  local bottom = body:point_set(function(_, y) return y < dp end)
  local top = body:point_set(function(_, y) return y > L - dp end)
  body:fix(bottom, "y")
  body:velocity_bc(top, "y", 1.0)
  local sim = lpm.simulation{body = body, damage = true, regularization = "paper"}
  sim:step(10)  -- first touches of the arrays and the threads
  sim:profile(true)
  sim:step(steps)
  local total = 0
  for _, p in ipairs(sim:profile()) do total = total + p.seconds end
  print(string.format("%d %d %d %.2f", dim, sim.particles, sim.threads, total / steps * 1e6))
end
