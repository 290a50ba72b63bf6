// Absurd values are refused at the call that gives them, and messages say what to fix
// (issue 38, items 3 and 4): step counts that overflow, tracker origins outside the body,
// materials whose stable step is absurd, parameters that overflow to inf, damaged or
// foreign checkpoints, restart= paths that are no file; suggestions for transposed letters
// and mistyped options; a binary file given as the case.
#include <hdf5.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include "support.hpp"

using namespace lpm::test;
using lpm::scripting::Interpreter;
using lpm::scripting::InterpreterOptions;

namespace {

// The small body's simulation (dt = 2.17e-7 s) with a set of all its particles.
Interpreter& with_sim(Interpreter& lua) {
  run_ok(lua, std::string(kSmallBody) +
                  "all = body:point_set(function() return true end)\n"
                  "sim = lpm.simulation{body = body}\n");
  return lua;
}

// Entry `at` of a dataset of doubles set to value, in place (a damaged or edited file).
void set_entry(const std::string& file, const std::string& dataset, std::size_t at, double value) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  REQUIRE(d >= 0);
  const hid_t space = H5Dget_space(d);
  std::vector<double> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  REQUIRE(at < values.size());
  REQUIRE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0);
  values[at] = value;
  REQUIRE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0);
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(f);
}

void check_error(Interpreter& lua, const std::string& code, const std::string& message) {
  const std::string error = run_error(lua, code);
  INFO(code);
  CHECK_MESSAGE(contains(error, message), error);
  CHECK_MESSAGE(error.rfind("test:1: ", 0) == 0, error);  // the line of the call
}

}  // namespace

TEST_CASE("a t_end or step count no run can reach is refused, not run as 0 steps") {
  Interpreter lua;
  with_sim(lua);
  // 1e300 s and 1e13 s are 4.6e305 and 4.6e19 steps: the count overflowed to a negative
  // Index, and the run took 0 steps without a word.
  check_error(lua, "sim:run{t_end = 1e300}",
              "bad argument #1 to 'run' (field 't_end': t_end = 1e+300 s lies 4.61069e+306 steps "
              "of dt = 2.16887e-07 s ahead of t = 0 s: a run takes at most 2^53");
  check_error(lua, "sim:run{t_end = 1e13}",
              "(field 't_end': t_end = 1e+13 s lies 4.61069e+19 steps");
  CHECK(eval(lua, "sim.step_count") == 0);
  // A step count past 2^53 ran (for ever); here a callback stops it after one step if so.
  run_ok(lua, "sim2 = lpm.simulation{body = body}\nsim2:on_step(1, function(s) s:stop() end)");
  check_error(lua, "sim2:step(math.maxinteger)", "goes past the most steps a run takes, 2^53");
  CHECK(eval(lua, "sim2.step_count") == 0);
  run_ok(lua, "sim:run{t_end = 1e-6}");  // 5 steps: what a run reaches is unchanged
  CHECK(eval(lua, "sim.step_count") == 5);
  // Intervals of the output: 1e300 s gave a row, frame or checkpoint every step.
  check_error(lua, "sim:output{file = 'x.h5', every = 1e300}",
              "(field 'every': 1e+300 s is 4.61069e+306 steps of dt = 2.16887e-07 s, more than a "
              "run takes");
  check_error(lua, "sim:output{file = 'x.h5', fields = {}, series_every = 1e300}",
              "(field 'series_every': 1e+300 s is");
  check_error(lua, "sim:output{file = 'x.h5', fields = {}, checkpoint_every = 1e300}",
              "(field 'checkpoint_every': 1e+300 s is");
}

TEST_CASE("a crack tracker's origin outside the body or not finite is refused") {
  Interpreter lua;
  with_sim(lua);
  // The body's box is [0, 0.010] x [0, 0.005]: an origin at x = 7 m gave a 7 m crack.
  check_error(
      lua, "sim:crack_tracker{name = 'a', origin = {7, 0.0025}, region = all}",
      "bad argument #1 to 'crack_tracker' (field 'origin': x = 7 m lies outside the body's box, "
      "x in [0, 0.01] m)");
  check_error(lua, "sim:crack_tracker{name = 'a', origin = {0.005, -1e-3}, region = all}",
              "(field 'origin': y = -0.001 m lies outside the body's box, y in [0, 0.005] m)");
  check_error(lua, "sim:crack_tracker{name = 'a', origin = {0 / 0, 0.0025}, region = all}",
              "(field 'origin': x = nan: a finite point of the body expected)");
  check_error(lua, "sim:crack_tracker{name = 'a', origin = {0.005, math.huge}, region = all}",
              "(field 'origin': y = inf: a finite point of the body expected)");
  // On the box's edge is in the body (a crack from the edge, as John and Shah's midspan).
  run_ok(lua, "t = sim:crack_tracker{name = 'edge', origin = {0.005, 0}, region = all}");
}

TEST_CASE("a material whose wave speed no solid has is refused at lpm.material") {
  Interpreter lua;
  // rho = 1e300 gave a stable step of 4e141 s; E = 1e300 one of 1e-152 s.
  check_error(
      lua, "lpm.material{E = 32e9, nu = 0.2, rho = 1e300}",
      "bad argument #1 to 'material' (field 'rho': E = 3.2e+10 Pa and rho = 1e+300 kg/m^3 give "
      "a wave speed sqrt(E/rho) = 1.78885e-145 m/s, outside what a solid can have [0.001, "
      "2.99792e+08] m/s");
  check_error(lua, "lpm.material{E = 1e300, nu = 0.2, rho = 2450}",
              "wave speed sqrt(E/rho) = 2.02031e+148 m/s");
  check_error(
      lua,
      "lpm.body{spacing = 1e-3, box = {0, 0, 1e-2, 1e-2}, material = {E = 1, nu = 0, rho = 1e7}}",
      "(field 'material': field 'rho': E = 1 Pa and rho = 1e+07 kg/m^3");
  // The softest and the stiffest solids pass: a gel, diamond, and a dimensionless E = rho = 1.
  run_ok(lua, "lpm.material{E = 1, nu = 0.45, rho = 1000}");
  run_ok(lua, "lpm.material{E = 1.05e12, nu = 0.1, rho = 3510}");
  run_ok(lua, "lpm.material{E = 1, nu = 0.2, rho = 1}");
}

TEST_CASE("a parameter that overflows to inf is refused as inf is") {
  InterpreterOptions options;
  options.params = {{"big", "1e400"}, {"small", "-1e400"}, {"word", "inf"}, {"fine", "1e300"}};
  Interpreter lua(options);
  CHECK(contains(run_error(lua, "lpm.param('big', 1)"),
                 "parameter big=1e400: the number is too large for a double (it reads as inf)"));
  CHECK(contains(run_error(lua, "lpm.param('small')"),
                 "parameter small=-1e400: the number is too large"));
  CHECK(contains(run_error(lua, "lpm.param('word', 1)"), "parameter word=inf: a number expected"));
  CHECK(eval(lua, "lpm.param('fine', 1)") == 1e300);
}

TEST_CASE("a tracker's default speed window at a tiny dt names dt") {
  Interpreter lua;
  run_ok(lua, std::string(kSmallBody) +
                  "all = body:point_set(function() return true end)\n"
                  "sim = lpm.simulation{body = body, dt = 1e-15}\n");
  // It blamed the speed window alone ("speed_window 2e-06 s spans 2e+09 steps").
  check_error(
      lua, "sim:crack_tracker{name = 'a', origin = {0.005, 0.0025}, region = all}",
      "(field 'speed_window': the default speed_window, 2e-06 s, spans 2e+09 steps of the time "
      "step dt = 1e-15 s; a window holds at most 100000 steps: give speed_window <= 1e-10 s, or "
      "a larger dt)");
  run_ok(lua,
         "sim:crack_tracker{name = 'a', origin = {0.005, 0.0025}, region = all, speed_window = "
         "1e-10}");
}

TEST_CASE("suggestions for transposed letters") {
  Interpreter lua;
  with_sim(lua);
  // One transposition is one edit (Damerau); as two edits these got no suggestion.
  check_error(lua, "sim:output{fiel = 'x.h5'}", "(unknown field 'fiel' (did you mean 'file'?))");
  check_error(lua, "sim:run{t_edn = 1e-6}", "(unknown field 't_edn' (did you mean 't_end'?))");
  check_error(lua, "sim:get('dmaage')", "(unknown field 'dmaage' (did you mean 'damage'?))");
}

TEST_CASE("a restored checkpoint whose values no run holds is refused, naming the dataset") {
  TempDir dir;
  Interpreter lua;
  with_sim(lua);
  const std::string good = dir / "good.h5";
  run_ok(lua, "sim:step(3)\nsim:checkpoint('" + good + "')");
  struct Edit {
    const char* dataset;
    double value;
    const char* message;
  };
  const Edit edits[] = {
      {"u", NAN, "dataset /state/u holds nan at particle 4 (finite expected)"},
      {"v", INFINITY, "dataset /state/v holds inf at particle 4 (finite expected)"},
      {"damage", 5.0, "dataset /state/damage holds 5 at particle 8 (damage lies in [0, 1])"},
      {"damage", -0.5, "dataset /state/damage holds -0.5 at particle 8"},
      {"stress_history", -1.0, "dataset /state/stress_history holds -1 at particle 8"},
      {"stress_history", INFINITY,
       "dataset /state/stress_history holds inf at particle 8 (the history "
       "of Eq. 5 is >= 0, and infinite only where D = 1)"},
  };
  for (const Edit& e : edits) {
    const std::string bad = dir / "bad.h5";
    fs::copy_file(good, bad, fs::copy_options::overwrite_existing);
    set_entry(bad, std::string("/state/") + e.dataset, 7, e.value);
    INFO(e.dataset, " = ", e.value);
    const std::string error = run_error(lua, "sim:restore('" + bad + "')");
    CHECK_MESSAGE(contains(error, "test:1: checkpoint '" + bad + "': " + e.message), error);
    CHECK(eval(lua, "sim.step_count") == 3);  // unchanged
  }
  run_ok(lua, "sim:restore('" + good + "')");
}

TEST_CASE("restart= and sim:restore with a directory, FIFO or device say what it is") {
  TempDir dir;
  Interpreter lua;
  with_sim(lua);
  CHECK(contains(run_error(lua, "sim:restore('" + dir.path().string() + "')"),
                 "': it is a directory, not a checkpoint file"));
  REQUIRE(::mkfifo((dir / "fifo").c_str(), 0600) == 0);
  CHECK(contains(run_error(lua, "sim:restore('" + (dir / "fifo") + "')"),
                 "': it is a FIFO, not a checkpoint file"));
  CHECK(contains(run_error(lua, "sim:restore('" + (dir / "none.h5") + "')"), "': no such file"));
  // restart= reads the checkpoint at the sim:output it continues.
  const std::string script = dir / "case.lua";
  write_file(script, std::string(kSmallBody) +
                         "sim = lpm.simulation{body = body}\n"
                         "sim:output{file = 'run.h5', fields = {}}\n");
  Child c =
      run_lpm({"-q", "run", script, "restart=" + dir.path().string()}, "", dir.path().string());
  CHECK(c.status == 1);
  CHECK(contains(c.err, "case.lua:6: checkpoint '" + dir.path().string() + "': it is a directory"));
  if (::geteuid() != 0) {
    MESSAGE("not root: no device node made (mknod), its case skipped");
    return;
  }
  const std::string device = dir / "null";  // a character device like /dev/null, in scratch
  REQUIRE(::mknod(device.c_str(), S_IFCHR | 0600, makedev(1, 3)) == 0);
  c = run_lpm({"-q", "run", script, "restart=" + device}, "", dir.path().string());
  CHECK(c.status == 1);
  CHECK(contains(c.err, "checkpoint '" + device + "': it is a device, not a checkpoint file"));
}

TEST_CASE("a mistyped option gets a suggestion, a binary case is not a Lua script") {
  Child c = run_lpm({"--thread", "1", "run", "x.lua"});
  CHECK(c.status == 2);
  CHECK(contains(c.err, "lpm: unknown option '--thread' (did you mean '--threads'?)"));
  c = run_lpm({"--quite", "run", "x.lua"});
  CHECK(contains(c.err, "unknown option '--quite' (did you mean '--quiet'?)"));
  c = run_lpm({"--threads=2", "--alow-unused", "run", "x.lua"});
  CHECK(contains(c.err, "unknown option '--alow-unused' (did you mean '--allow-unused'?)"));
  // A binary file gave a Lua syntax error ("unexpected symbol near ...").
  TempDir dir;
  const std::string binary = dir / "case.lua";
  write_file(binary, std::string("\x7f"
                                 "ELF\x02\x01\x01\0\0\0junk",
                                 14));
  c = run_lpm({"run", binary});
  CHECK(c.status == 1);
  CHECK(contains(c.err,
                 binary + ": not a Lua script (it holds binary data: a NUL byte at offset 7)"));
  // A run file or checkpoint given as the case: HDF5's signature opens it.
  const std::string h5 = dir / "run.h5";
  write_file(h5, std::string("\x89HDF\r\n\x1a\n\0\0\0\0", 12));
  Interpreter lua;
  std::string error;
  CHECK_FALSE(lua.run_file(h5, &error));
  CHECK(error == h5 + ": not a Lua script (it is an HDF5 file: give the case's .lua file)");
}
