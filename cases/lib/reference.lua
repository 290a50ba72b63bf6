--[[ A benchmark's result beside its reference values (docs/benchmarks.md): one row per
quantity, lpm's value, the reference, the band, and whether the value is in the band; the
last line `<case>: N of M reference quantities in band`. A NaN (an event the run did not
reach) is out of band.

  local reference = dofile(lib .. "reference.lua")
  reference.report("kalthoff_winkler", {
    {"crack angle [deg]", angle, "about 70 (experiment)", 65, 75},
    {"max tip speed [m/s]", vmax, "below c_R = 2803", nil, 2803},
  })

A row is {name, value, reference text, low, high}; a nil end is open, the ends belong to the
band.
]]
local M = {}

local function cell(v)
  if type(v) ~= "number" then return tostring(v) end
  if v ~= v then return "nan" end
  return string.format("%.4g", v)
end

local function pad(text, width, right)
  local fill = string.rep(" ", width - #text)
  return right and fill .. text or text .. fill
end

function M.report(case, rows)
  local function band(r)
    if r[4] and r[5] then return cell(r[4]) .. " - " .. cell(r[5]) end
    if r[5] then return "<= " .. cell(r[5]) end
    return ">= " .. cell(r[4])
  end
  local lines, width, n = {}, {8, 3, 9, 4}, 0
  for _, r in ipairs(rows) do
    local v = r[2]
    -- A value that is no number, or NaN, is out of band.
    local ok = type(v) == "number" and v == v and (r[4] == nil or v >= r[4]) and
               (r[5] == nil or v <= r[5])
    if ok then n = n + 1 end
    local line = {r[1], cell(v), r[3], band(r), ok and "yes" or "no"}
    for i = 1, 4 do width[i] = math.max(width[i], #line[i]) end
    lines[#lines + 1] = line
  end
  local function row(line)
    print(pad(line[1], width[1]) .. "  " .. pad(line[2], width[2], true) .. "  " ..
          pad(line[3], width[3]) .. "  " .. pad(line[4], width[4]) .. "  " .. line[5])
  end
  row({"quantity", "lpm", "reference", "band", "in band"})
  for _, line in ipairs(lines) do row(line) end
  print(string.format("%s: %d of %d reference quantities in band", case, n, #rows))
  return n, #rows
end

return M
