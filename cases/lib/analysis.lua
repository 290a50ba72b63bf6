-- Small analysis helpers shared by the benchmark cases: crack angles, branch detection,
-- mirror symmetry of a damage field. Pure Lua over arrays from sim:get().
local M = {}

-- Angle in degrees of the line from a to b, measured from the x axis.
function M.angle_deg(a, b)
  return math.deg(math.atan(b[2] - a[2], b[1] - a[1]))
end

-- Relative mismatch of a damage field and its mirror image about the line
-- coord[axis] = centre: sum |D(p) - D(mirror p)| / sum (D(p) + D(mirror p)).
-- Particles are matched on the lattice grid (spacing dp); a particle without a mirror
-- counts with D(mirror) = 0.
function M.mirror_mismatch(sim, axis, centre, dp)
  local X = sim:get("reference_position")
  local D = sim:get("damage")
  local n = #D
  local dim = #X // n
  local floor = math.floor
  -- Cells (centres sit at (i + 1/2) dp) numbered densely over the body's bounding box, so
  -- that the lookup table is a Lua array: no string per particle, and no hash of packed
  -- integers (whose collisions made this quadratic on a large body).
  local lo, hi = {}, {}
  for a = 1, dim do lo[a], hi[a] = math.huge, -math.huge end
  for p = 1, n do
    local b = (p - 1) * dim
    for a = 1, dim do
      local c = floor(X[b + a] / dp)
      if c < lo[a] then lo[a] = c end
      if c > hi[a] then hi[a] = c end
    end
  end
  local stride, cells = {}, 1
  for a = 1, dim do stride[a], cells = cells, cells * (hi[a] - lo[a] + 1) end
  local function cell(b, mirror)  -- the cell's number, or nil outside the box
    local k = 1
    for a = 1, dim do
      local x = X[b + a]
      if mirror and a == axis then x = 2 * centre - x end
      local c = floor(x / dp)
      if c < lo[a] or c > hi[a] then return nil end
      k = k + (c - lo[a]) * stride[a]
    end
    return k
  end
  local at = {}
  for k = 1, cells do at[k] = -1.0 end  -- -1: no particle in the cell
  for p = 1, n do at[cell((p - 1) * dim, false)] = D[p] end
  local diff, total = 0.0, 0.0
  for p = 1, n do
    local d = D[p]
    local k = cell((p - 1) * dim, true)
    local m = k and at[k] or -1.0
    if m < 0.0 then m = 0.0 end
    diff = diff + (d > m and d - m or m - d)
    total = total + d + m
  end
  if total == 0 then return 0.0 end
  return diff / total
end

-- Records a crack tracker's tip, Eq. 12 length and resampled path length at a time, for
-- the summaries.
function M.recorder()
  return { t = {}, x = {}, y = {}, len = {}, path = {} }
end
function M.record(rec, t, tracker)
  local n = #rec.t + 1
  local tip = tracker:tip()
  rec.t[n], rec.x[n], rec.y[n] = t, tip[1], tip[2]
  rec.len[n], rec.path[n] = tracker:length(), tracker:path_length()
end

-- Records two trackers now and every `window` seconds of the run (Eq. 11 speeds and angles
-- are read from the records afterwards). The records are persisted (sim:persist), so a run
-- continued from a checkpoint (restart=FILE) gets them back. Returns both records and the
-- function that records, for one more sample after the run.
function M.record_tips(sim, upper, lower, window)
  local rec_up, rec_low = M.recorder(), M.recorder()
  local function record()
    M.record(rec_up, sim.time, upper)
    M.record(rec_low, sim.time, lower)
  end
  record()
  sim:persist("records", {upper = rec_up, lower = rec_low})
  sim:on_step(math.max(1, math.floor(window / sim.dt + 0.5)), record)
  return rec_up, rec_low, record
end

-- Largest crack speed in a record by Eq. 11 over a sliding window of `window` seconds (the
-- Eq. 12 length gained in the window over its duration): the paper's measure, kept as
-- max_tip_speed_eq11. Over one step the tip of Fig. 3 moves 0 or >= dp, and the tip hops
-- across a band a few particles wide add to that length, so this overestimates; the
-- summaries' max_tip_speed is tracker:max_speed(), a least-squares fit of the resampled
-- path length (docs/lua-api.md, sim:crack_tracker).
function M.max_speed(rec, window)
  local vmax, j = 0.0, 1
  for i = 2, #rec.t do
    while j < i and rec.t[i] - rec.t[j + 1] >= window do j = j + 1 end
    local dt = rec.t[i] - rec.t[j]
    if dt >= window then vmax = math.max(vmax, (rec.len[i] - rec.len[j]) / dt) end
  end
  return vmax
end

-- The record's entry nearest to time t (latest one not after t).
function M.at_time(rec, t)
  local k = 1
  for i = 1, #rec.t do if rec.t[i] <= t then k = i end end
  return k
end

-- Runs the simulation to each time of `times` not past t_end and writes a damage picture
-- there, named <stem>_damage_<t in µs, `digits` wide>us.png.
-- A picture time a restored run (restart=FILE) has passed by a step or more was drawn by
-- the run that wrote the checkpoint: it is skipped.
function M.run_with_pictures(sim, times, t_end, stem, digits)
  for _, t in ipairs(times) do
    if t <= t_end and sim.time - t < sim.dt * (1 - 1e-6) then
      sim:run{t_end = t}
      sim:snapshot{field = "damage", file = string.format("%s_damage_%0" .. digits .. "dus.png",
                                                          stem, math.floor(t * 1e6 + 0.5))}
    end
  end
end

-- Counts the cracks that cross circles about a point: the crossing count of a crack that
-- leaves the point is 1 per circle, a branched one 2 (or more). A circle is sampled every
-- dp of arc, starting at angle `start` (radians, put it in a hole or notch so no crack
-- wraps around the start); a sample is cracked when the particle of its lattice cell
-- exists and D >= 0.95 (the paper's "fully damaged"). Cracked samples closer than `gap`
-- samples merge into one crossing, so a band 1-3 particles wide counts once.
-- In 3D a cell is the column through the thickness at its mid layer (`z`).
function M.crack_counter(sim, dp, centre, start, gap, z)
  local X = sim:get("reference_position")
  local n = #sim:get("damage")
  local dim = #X // n
  local cells = {}
  local kz = z and math.floor(z / dp) or nil
  for p = 1, n do
    local i, j = math.floor(X[(p - 1) * dim + 1] / dp), math.floor(X[(p - 1) * dim + 2] / dp)
    if dim == 2 or math.floor(X[(p - 1) * dim + 3] / dp) == kz then cells[i * 1000003 + j] = p end
  end
  gap = gap or 2
  local counter = {}
  -- Number of separate crossings of the circle of radius r for the damage field D.
  function counter.crossings(D, r)
    local m = math.max(8, math.floor(2 * math.pi * r / dp))
    local runs, last = 0, -math.huge
    for s = 0, m - 1 do
      local a = start + 2 * math.pi * s / m
      local i = math.floor((centre[1] + r * math.cos(a)) / dp)
      local j = math.floor((centre[2] + r * math.sin(a)) / dp)
      local p = cells[i * 1000003 + j]
      if p and D[p] >= 0.95 then
        if s - last > gap then runs = runs + 1 end
        last = s
      end
    end
    return runs
  end
  return counter
end

return M
