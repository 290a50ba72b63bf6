// Checkpoint and restart from Lua: sim:output{checkpoint_every}, lpm run ... restart=FILE,
// sim:checkpoint / sim:restore, sim:persist. A run killed after a checkpoint and continued
// from it writes the same file, bit for bit, as the run that was never stopped.
#include <cmath>
#include <filesystem>
#include <set>

#include "../h5_reader.hpp"
#include "support.hpp"

using lpm::scripting::Interpreter;
using namespace lpm::test;

namespace {

// Every dataset the plate run writes, and its summary, compared exactly.
void check_same_run(const std::string& a, const std::string& b, int frames) {
  Reader ra(a), rb(b);
  std::vector<std::string> names = {"time", "kinetic_energy", "strain_energy", "external_work",
                                    "dissipated_energy", "crack/notch/tip", "crack/notch/speed",
                                    "crack/notch/length", "crack/notch/path_length",
                                    "crack/notch/speed_fit", "reaction/top"};
  for (auto& n : names) n = "/series/" + n;
  for (int k = 0; k < frames; ++k)
    for (const char* f : {"displacement", "damage", "stress"})
      names.push_back("/fields/" + std::to_string(k) + "/" + f);
  for (const auto& n : names) {
    INFO(n);
    CHECK(ra.shape(n) == rb.shape(n));
    CHECK(ra.values(n) == rb.values(n));
  }
  CHECK_FALSE(rb.exists("/fields/" + std::to_string(frames)));
  for (const char* key : {"crack", "records", "peak", "last_record"}) {
    INFO(key);
    CHECK(ra.attribute_double("/summary", key) == rb.attribute_double("/summary", key));
  }
}

}  // namespace

TEST_SUITE("checkpoint") {

TEST_CASE("a run killed after a checkpoint and restarted writes the uninterrupted run's file") {
  TempDir dir;
  const std::string script = data_file("restart_plate.lua");
  const Child whole = run_lpm({"-q", "run", script, "out=whole.h5"}, "", dir.path().string());
  REQUIRE_MESSAGE(whole.status == 0, whole.err);
  // Killed at step 154 (the hook's 22nd call), after the checkpoint of step 140 and after
  // series rows and a frame that the checkpoint does not know: the restart drops them.
  const Child killed = run_lpm({"-q", "run", script, "out=cut.h5", "die=150"}, "", dir.path().string());
  CHECK(killed.status == 9);
  {
    Reader ckpt(dir / "cut.checkpoint.h5");
    CHECK(ckpt.attribute_int("/", "step") == 140);
    Reader cut(dir / "cut.h5");
    CHECK(cut.shape("/series/time")[0] > static_cast<hsize_t>(ckpt.attribute_double("/extra", "output.rows")));
  }
  const Child resumed = run_lpm({"-q", "run", script, "out=cut.h5", "restart=cut.checkpoint.h5"}, "",
                                dir.path().string());
  REQUIRE_MESSAGE(resumed.status == 0, resumed.err);
  check_same_run(dir / "whole.h5", dir / "cut.h5", 7);
  Reader cut(dir / "cut.h5");
  CHECK(cut.attribute_string("/summary", "restored") == "cut.checkpoint.h5");
  CHECK(contains(cut.attribute_string("/", "restarts"), "continued at step 140 (t = "));
  CHECK_FALSE(Reader(dir / "whole.h5").has_attribute("/", "restarts"));
  CHECK(Reader(dir / "whole.h5").attribute_string("/summary", "restored") == "no");
  // The sidecar lists the same frames, in the same words but for the file's name.
  std::string xmf = read_file(dir / "cut.xmf");
  for (std::size_t at; (at = xmf.find("cut.h5")) != std::string::npos;) xmf.replace(at, 6, "whole.h5");
  CHECK(xmf == read_file(dir / "whole.xmf"));

  // A restart whose script builds another simulation is refused, naming what differs.
  const Child other = run_lpm({"-q", "run", script, "out=cut.h5", "dp=1e-3", "restart=cut.checkpoint.h5"},
                              "", dir.path().string());
  CHECK(other.status == 1);
  CHECK(contains(other.err, "restart_plate.lua:22: checkpoint 'cut.checkpoint.h5' does not belong to "
                            "this simulation: its lattice differs"));
  // A checkpoint that no sim:output of the script continues is an error, not a silent rerun.
  const Child unused = run_lpm({"-q", "run", script, "out=elsewhere.h5", "restart=cut.checkpoint.h5"},
                               "", dir.path().string());
  CHECK(unused.status == 1);
  CHECK(contains(unused.err, "lpm: restart=cut.checkpoint.h5 was not used"));
  const Child twice = run_lpm({"run", script, "restart=a", "restart=b"}, "", dir.path().string());
  CHECK(twice.status == 2);
  CHECK(contains(twice.err, "restart= given twice"));
}

TEST_CASE("sim:checkpoint and sim:restore continue a run in the same script") {
  TempDir dir;
  Interpreter lua;
  run_ok(lua, std::string(kSmallBody) + R"lua(
    local function build()
      local b = lpm.body{lattice = "square", spacing = 1e-3, box = {0, 0, 0.010, 0.005},
                         thickness = 0.01, material = mat}
      local left = b:point_set(function(x, y) return x < 1e-3 end)
      b:velocity_bc(left, "x", lpm.ramp(-20, 1e-6))
      return lpm.simulation{body = b}
    end
    a = build(); a:run{t_end = 4e-6}
    b = build(); b:run{t_end = 2e-6}
    b:checkpoint(")lua" + (dir / "c.h5") + R"lua(")
    c = build(); c:restore(")lua" + (dir / "c.h5") + R"lua(")
    same_time = c.time == b.time and c.step_count == b.step_count
    c:run{t_end = 4e-6}
    local ua, uc = a:get("displacement"), c:get("displacement")
    local da, dc = a:get("damage"), c:get("damage")
    equal = #ua == #uc
    for i = 1, #ua do equal = equal and ua[i] == uc[i] end
    for i = 1, #da do equal = equal and da[i] == dc[i] end
    damaged = 0
    for i = 1, #da do damaged = math.max(damaged, da[i]) end
  )lua");
  CHECK(eval(lua, "same_time and 1 or 0") == 1);
  CHECK(eval(lua, "equal and 1 or 0") == 1);
  CHECK(eval(lua, "damaged") > 0.5);  // the comparison covers a damaging run
  CHECK(eval_string(lua, "c.restored_from") == dir / "c.h5");
  // Restoring into a simulation that already writes an output would mix two runs in it.
  run_ok(lua, "d = lpm.simulation{body = body}; d:output{file = '" + (dir / "d.h5") + "', fields = {}}");
  CHECK(contains(run_error(lua, "d:restore('" + (dir / "c.h5") + "')"),
                 "sim:restore must come before sim:output"));
  CHECK(contains(run_error(lua, "d:restore('" + (dir / "none.h5") + "')"), "no such file"));
  CHECK(contains(run_error(lua, "a:checkpoint('" + (dir / "no/dir/c.h5") + "')"), "checkpoint '"));
}

TEST_CASE("sim:output{checkpoint_every} from a step callback writes checkpoints in that run") {
  TempDir dir;
  Interpreter lua;
  run_ok(lua, std::string(kSmallBody) + R"lua(
    local b = lpm.body{lattice = "square", spacing = 1e-3, box = {0, 0, 0.010, 0.005},
                       thickness = 0.01, material = mat}
    sim = lpm.simulation{body = b}
    sim:on_step(5, function(s)
      if s.step_count == 5 then
        s:output{file = ")lua" +
                  (dir / "late.h5") + R"lua(", fields = {}, checkpoint_every = 4 * s.dt}
      end
    end)
    sim:step(20)
  )lua");
  // The run driver takes the cadence from the callback on: checkpoints at steps 8, 12, ...
  REQUIRE(std::filesystem::exists(dir / "late.checkpoint.h5"));
  Reader r(dir / "late.checkpoint.h5");
  CHECK(r.attribute_int("/", "step") == 20);
}

TEST_CASE("sim:persist saves tables exactly and refuses what it cannot save") {
  TempDir dir;
  Interpreter lua;
  run_ok(lua, std::string(kSmallBody) + R"lua(
    s1 = lpm.simulation{body = body}
    t = {x = {0.1, -0.0, 1 / 3, 1e308, 5e-324, 1 / 0, -1 / 0, 0 / 0}, n = math.mininteger,
         m = math.maxinteger, s = "a\0b\"\\\n\255", flag = false, [2.5] = "key", nested = {{}}}
    keep = t.x  -- another reference to a nested table: restored in place, it sees the values
    s1:persist("t", t)
    s1:checkpoint(")lua" + (dir / "p.h5") + R"lua(")
    t.x[1] = 99; t.extra = 1; t.n = 0; t.nested = nil
    s2 = lpm.simulation{body = body}
    u = {x = keep, extra = "stale"}
    s2:restore(")lua" + (dir / "p.h5") + R"lua(")
    s2:persist("t", u)  -- a table persisted after the restore is filled then
    bits = function(v) return string.format("%a", v) end
  )lua");
  CHECK(eval(lua, "rawequal(u.x, keep) and 1 or 0") == 1);
  CHECK(eval_string(lua, "bits(u.x[1]) .. bits(u.x[2]) .. bits(u.x[3]) .. bits(u.x[4]) .. bits(u.x[5])") ==
        eval_string(lua, "bits(0.1) .. bits(-0.0) .. bits(1/3) .. bits(1e308) .. bits(5e-324)"));
  CHECK(eval(lua, "(u.x[6] == 1/0 and u.x[7] == -1/0 and u.x[8] ~= u.x[8]) and 1 or 0") == 1);
  CHECK(eval(lua, "(u.n == math.mininteger and math.type(u.n) == 'integer' and u.m == math.maxinteger) and 1 or 0") == 1);
  CHECK(eval(lua, "(u.s == 'a\\0b\"\\\\\\n\\255' and u.flag == false and u[2.5] == 'key') and 1 or 0") == 1);
  CHECK(eval(lua, "(u.extra == nil and type(u.nested[1]) == 'table') and 1 or 0") == 1);

  CHECK(contains(run_error(lua, "s1:persist('f', {a = {print}})"), "f.a[1]: a function cannot be saved"));
  CHECK(contains(run_error(lua, "local c = {}; c.self = c; s1:persist('c', c)"),
                 "c.self refers back to a table that contains it"));
  CHECK(contains(run_error(lua, "s1:persist('t', {})"), "a table named 't' is persisted already"));
  CHECK(contains(run_error(lua, "s1:persist('k', {[{}] = 1})"), "a table key cannot be saved"));
}

}  // TEST_SUITE
