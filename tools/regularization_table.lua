--[[ H_S of the benchmark materials (docs/theory.md §5) and the CPU time of its set-up.

For each benchmark material at the spacings its cases use, a small body's simulation is made
with the chosen regularisation and its H_S printed to 17 digits (`isotropic`: the axis value
and the lattice diagonal's, sim.H_S_diagonal, and in 3D the (110) planes', sim.H_S_face) with the CPU seconds the
simulation's set-up took (the band-cell roots; os.clock, this process).

  lpm --threads 1 run tools/regularization_table.lua                       # 'energy'
  lpm --threads 1 run tools/regularization_table.lua regularization=isotropic only=ct

Two builds that print the same H_S digits choose the same damage law.
]]
local here = debug.getinfo(1, "S").source:match("^@(.*[/\\])") or ""
local M = dofile(here .. "../cases/lib/materials.lua")
local reg = lpm.param("regularization", "energy")
local only = lpm.param("only")  -- one material's rows
local cases = {
  {"kw", 0.5e-3, "plane_stress"}, {"kw", 0.25e-3, "plane_stress"}, {"kw", 0.125e-3, "plane_stress"},
  {"branching", 1e-3, "plane_stress"}, {"branching", 0.5e-3, "plane_stress"},
  {"branching", 0.5e-3, "plane_strain"},
  {"john_shah", 2e-3, "plane_stress"}, {"john_shah", 1e-3, "plane_stress"},
  {"john_shah", 0.5e-3, "plane_stress"},
  {"ct", 2e-3, "plane_stress"}, {"ct", 1e-3, "plane_stress"},
  {"ct", 2e-3, "3d"}, {"kw", 0.5e-3, "3d"},
}
for _, c in ipairs(cases) do
  local name, dp, model = c[1], c[2], c[3]
  if only == nil or name == only then
    local threeD = model == "3d"
    local body = lpm.body{lattice = threeD and "cubic" or "square", spacing = dp,
                          box = threeD and {0, 0, 0, 6 * dp, 6 * dp, 6 * dp} or {0, 0, 6 * dp, 6 * dp},
                          thickness = not threeD and 1e-3 or nil, model = model,
                          material = lpm.material(M[name])}
    local t0 = os.clock()
    local sim = lpm.simulation{body = body, damage = true, regularization = reg}
    local function value(v) return v and string.format("%.17g", v) or "-" end
    print(string.format("%-10s %-8g %-12s H_S %.17g  diagonal %s%s  %.3f s CPU", name, dp, model,
      sim.H_S, value(sim.H_S_diagonal), sim.H_S_face and "  face " .. value(sim.H_S_face) or "",
      os.clock() - t0))
  end
end
