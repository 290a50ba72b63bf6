// The lpm executable: commands, options, parameters, exit codes, and the console fed by a pipe.
#include "support.hpp"

using namespace lpm::test;

namespace {
// `lpm run` of a script, written to path, of kSmallBody (lines 1-4) followed by lines.
Child run_after_small_body(const std::string& path, const std::string& lines) {
  write_file(path, std::string(kSmallBody) + lines);
  return run_lpm({"run", path});
}
}  // namespace

TEST_CASE("lpm --help, --version and bad command lines") {
  Child c = run_lpm({"--help"});
  CHECK(c.status == 0);
  CHECK(contains(c.out, "Usage:"));
  CHECK(contains(c.out, "lpm [options] run CASE.lua"));
  CHECK(contains(c.out, "--threads N"));
  c = run_lpm({"--version"});
  CHECK(c.status == 0);
  CHECK(contains(c.out, std::string("lpm ") + LPM_VERSION));
  c = run_lpm({});
  CHECK(c.status == 2);
  CHECK(contains(c.err, "no command given"));
  c = run_lpm({"frobnicate"});
  CHECK(c.status == 2);
  CHECK(contains(c.err, "unknown command 'frobnicate'"));
  c = run_lpm({"--frob", "run", "x.lua"});
  CHECK(c.status == 2);
  CHECK(contains(c.err, "unknown option '--frob'"));
  c = run_lpm({"--threads", "zero", "run", "x.lua"});
  CHECK(c.status == 2);
  c = run_lpm({"run", data_file("notched_plate.lua"), "not-a-parameter"});
  CHECK(c.status == 2);
  CHECK(contains(c.err, "parameters read name=value, got 'not-a-parameter'"));
}

TEST_CASE("lpm run: parameters, summary, threads, exit codes") {
  const std::string plate = data_file("notched_plate.lua");
  Child c = run_lpm({"run", plate, "t_end=1e-6", "--threads", "1"});
  CHECK(c.status == 0);
  CHECK(contains(c.out, "summary:\n  crack_length = "));
  CHECK(contains(c.out, "  steps = 5\n"));  // ceil(1 us / dt): the parameter reached the script
  CHECK(c.err.empty());                     // stderr is no terminal: no progress line
  c = run_lpm({"--quiet", plate, "t_end=1e-6"});  // CASE.lua alone means run
  CHECK(c.status == 0);
  CHECK(c.out.empty());  // --quiet: no summary print-out
  // --profile: every simulation's phase times on stderr when it is collected (here when the
  // script ends), with its step count; the summary on stdout is unchanged.
  c = run_lpm({"--profile", "run", plate, "t_end=1e-6", "--threads", "1"});
  CHECK(c.status == 0);
  CHECK(contains(c.out, "  steps = 5\n"));
  CHECK(contains(c.err, "profile of simulation 1 (at step 5, "));
  CHECK(contains(c.err, "  predict "));
  CHECK(contains(c.err, "  forces "));

  // A parameter the script never reads is an error, named, with a guess.
  c = run_lpm({"run", plate, "tend=1e-6", "t_end=1e-6"});
  CHECK(c.status == 1);
  CHECK(contains(c.err, "lpm: error: parameter 'tend' was given but " + plate +
                            " never reads it (did you mean 't_end'?)"));
  c = run_lpm({"run", "--allow-unused", plate, "tend=1e-6", "t_end=1e-6"});
  CHECK(c.status == 0);
  CHECK(contains(c.err, "lpm: warning: parameter 'tend'"));

  // A parameter that is no number where the script expects one. The script stops there,
  // so the parameters after it are not reported as unused (it never got to read them).
  c = run_lpm({"run", plate, "dp=fine", "t_end=1e-6"});
  CHECK(c.status == 1);
  CHECK(contains(c.err, plate + ":3: parameter dp=fine: a number expected"));
  CHECK_FALSE(contains(c.err, "never reads it"));
}

TEST_CASE("lpm run: a summary says why its NaN values are NaN") {
  TempDir dir;
  const Child c = run_after_small_body(
      dir / "nan.lua",
      "sim = lpm.simulation{body = body}\n"
      "t = sim:crack_tracker{name = 'c', origin = {0, 0}, region = function() return true end}\n"
      "sim:step(2)\n"
      "sim:summary{initiation_time = t:initiation_time() or 0 / 0, steps = 2}\n");
  CHECK(c.status == 0);
  CHECK(contains(c.out, "  initiation_time = nan\n"));
  CHECK(contains(c.out, "(nan: initiation_time was not reached by t = "));
  CHECK(contains(c.out, "no crack tracker saw a fully damaged particle"));
}

TEST_CASE("lpm run: a predicate that returns a number warns once; error({}) has a position") {
  TempDir dir;
  const std::string script = dir / "pred.lua";
  const Child c = run_after_small_body(script,
                                       "local s = body:point_set(function(x, y) return 0 end)\n"
                                       "print(s:count())\n"
                                       "error({})\n");
  CHECK(c.status == 1);
  // Once, with the predicate's line, though it was called for every particle.
  CHECK(contains(c.err, "lpm: warning: " + script + ":5: the predicate returned 0, not a boolean"));
  CHECK(c.err.find("the predicate returned") == c.err.rfind("the predicate returned"));
  CHECK(contains(c.err, script + ":7: (error object is a table value)"));
}

TEST_CASE("lpm run: script errors and refused output paths") {
  TempDir dir;
  const std::string broken = dir / "broken.lua";
  write_file(broken, "local a = 1\nlocal b = a + nil\n");
  Child c = run_lpm({"run", broken});
  CHECK(c.status == 1);
  CHECK(c.err.rfind(broken + ":2: attempt to perform arithmetic on a nil value", 0) == 0);
  CHECK(contains(c.err, "stack traceback:"));
  c = run_lpm({"run", dir / "missing.lua"});
  CHECK(c.status == 1);
  CHECK(contains(c.err, "cannot open"));

  // The output file is opened at sim:output, before the run: nothing runs, nothing prints.
  const std::string plate = data_file("notched_plate.lua");
  c = run_lpm({"run", plate, "out=/nonexistent-dir/plate.h5"});
  CHECK(c.status == 1);
  CHECK(c.err.rfind(plate + ":24: cannot write output file '/nonexistent-dir/plate.h5'", 0) == 0);
  CHECK_FALSE(contains(c.out, "summary"));

  // An output file written through a relative path, from the working directory.
  c = run_lpm({"run", plate, "out=plate.h5", "t_end=1e-6"}, "", dir.path().string());
  CHECK(c.status == 0);
  CHECK(fs::exists(dir / "plate.h5"));
  CHECK(fs::exists(dir / "plate.xmf"));
}

TEST_CASE("lpm console evaluates piped input and survives errors") {
  const std::string input =
      "x = 0\n"
      "for i = 1, 3 do\n"  // a statement over three lines
      "  x = x + i\n"
      "end\n"
      "x * 100\n"  // a bare expression prints its value: 600
      "sim:step(2)\n"
      "'steps ' .. sim.step_count\n"
      "error('deliberate')\n"  // an error prints, the console goes on
      "'after ' .. sim.step_count\n"
      "math.max(7,\n"  // an expression over two lines
      "  8)\n"
      "local t = {a = 1, 2, 3}\n"
      "{a = 1, 2, 3}\n"
      "sim:energy().kinetic > 0\n"
      "body:count(), #sim:get('damage')\n"
      "sim:get('nope')\n"
      "print('done')\n";
  const Child c = run_lpm({"console", data_file("notched_plate.lua")}, input);
  CHECK(c.status == 1);  // piped input with a failure
  CHECK(contains(c.out, "600\n"));
  CHECK(contains(c.out, "steps 2\n"));
  CHECK(contains(c.out, "after 2\n"));
  CHECK(contains(c.out, "8\n"));
  CHECK(contains(c.out, "{2, 3, a = 1}\n"));
  CHECK(contains(c.out, "true\n"));
  CHECK(contains(c.out, "800\t800\n"));
  CHECK(contains(c.out, "done\n"));
  CHECK(contains(c.err, "stdin:1: deliberate"));
  CHECK(contains(c.err, "stdin:1: bad argument #1 to 'get' (unknown field 'nope'"));
  CHECK_FALSE(contains(c.out, "> "));  // no prompts on a pipe

  // The case's main-chunk locals are in reach; a global of the same name wins.
  TempDir dir;
  write_file(dir / "locals.lua",
             "local answer = 42\nlocal shadow = 1\nshadow = 2\n"
             "local function twice(x) return 2 * x end\n");
  const Child locals = run_lpm({"console", dir / "locals.lua"}, "answer\nshadow\ntwice(4)\n");
  CHECK(locals.status == 0);
  CHECK(locals.out == "42\n2\n8\n");

  // Without a script, and with a clean exit.
  const Child bare = run_lpm({"console"}, "1 + 1\nlpm.console\n");
  CHECK(bare.status == 0);
  CHECK(bare.out == "2\ntrue\n");
  // exit and quit leave (nothing after them runs); help prints the console's words.
  const Child left = run_lpm({"console"}, "help\n1 + 2\nquit\nprint('not reached')\n");
  CHECK(left.status == 0);
  CHECK(contains(left.out, "exit, quit, Ctrl-D   leave"));
  CHECK(contains(left.out, "3\n"));
  CHECK_FALSE(contains(left.out, "not reached"));
  CHECK(run_lpm({"console"}, "exit\nerror('x')\n").status == 0);
  const Child methods = run_lpm({"console", data_file("notched_plate.lua")}, "help(sim)\n");
  CHECK(contains(methods.out, "methods: "));
  CHECK(contains(methods.out, "run()"));
  // An unfinished statement at the end of input is reported.
  const Child cut = run_lpm({"console"}, "for i = 1, 2 do\n");
  CHECK(cut.status == 1);
  CHECK(contains(cut.err, "'end' expected"));
}

TEST_CASE("lpm sets a passive OpenMP wait policy unless the user chose one") {
  // Spinning waiters slow a shared machine down (docs/threads.md); libgomp reads the policy
  // at load time, so lpm restarts itself with it: the script sees it in its environment.
  const char* saved_policy = std::getenv("OMP_WAIT_POLICY");
  const char* saved_spin = std::getenv("GOMP_SPINCOUNT");
  const std::string policy = saved_policy ? saved_policy : "", spin = saved_spin ? saved_spin : "";
  const std::string probe = "print(os.getenv('OMP_WAIT_POLICY'), os.getenv('GOMP_SPINCOUNT'))\n";
  unsetenv("OMP_WAIT_POLICY");
  unsetenv("GOMP_SPINCOUNT");
  CHECK(run_lpm({"console"}, probe).out == "passive\tnil\n");
  setenv("OMP_WAIT_POLICY", "active", 1);
  CHECK(run_lpm({"console"}, probe).out == "active\tnil\n");
  unsetenv("OMP_WAIT_POLICY");
  setenv("GOMP_SPINCOUNT", "1000", 1);
  CHECK(run_lpm({"console"}, probe).out == "nil\t1000\n");
  unsetenv("GOMP_SPINCOUNT");
  if (saved_policy) setenv("OMP_WAIT_POLICY", policy.c_str(), 1);
  if (saved_spin) setenv("GOMP_SPINCOUNT", spin.c_str(), 1);
}

TEST_CASE("lpm steps a small body on one thread unless a thread count was chosen") {
  // docs/threads.md: below the crossover (50000 particles in 2D) one thread is faster, so a
  // 10 x 10 plate steps on one and a 230 x 230 plate on all lpm.threads; --threads and
  // OMP_NUM_THREADS are a choice, kept whatever the size. sim.threads says what the steps
  // use; a step runs in between (the run loop sets and restores the count).
  const char* saved = std::getenv("OMP_NUM_THREADS");
  const std::string kept = saved ? saved : "";
  const std::string probe =
      "local m = lpm.material{E = 1e9, nu = 0.25, rho = 1000}\n"
      "local function sim(n)\n"
      "  local b = lpm.body{lattice = 'square', spacing = 1e-3, box = {0, 0, n * 1e-3, n * 1e-3},\n"
      "                     thickness = 1e-3, model = 'plane_stress', material = m}\n"
      "  return lpm.simulation{body = b}\n"
      "end\n"
      "local small, large = sim(10), sim(230)\n"
      "small:step(2)\n"
      "large:step(2)\n"
      "-- Inside the small body's run (one thread), the large one still gets all.\n"
      "local inside\n"
      "small:on_step(1, function() inside = large.threads; large:step(1) end)\n"
      "small:step(1)\n"
      "print(small.particles, small.threads, large.particles, large.threads == lpm.threads,\n"
      "      inside == lpm.threads, lpm.threads)\n";
  TempDir dir;
  const std::string script = dir / "probe.lua";
  write_file(script, probe);
  unsetenv("OMP_NUM_THREADS");
  Child c = run_lpm({"-q", "run", script});
  CHECK(c.status == 0);
  // lpm.threads: the count OpenMP gives this process (every core it may use).
  CHECK(c.out.rfind("100\t1\t52900\ttrue\ttrue\t", 0) == 0);
  c = run_lpm({"-q", "--threads", "2", "run", script});
  CHECK(c.out == "100\t2\t52900\ttrue\ttrue\t2\n");
  setenv("OMP_NUM_THREADS", "2", 1);
  c = run_lpm({"-q", "run", script});
  CHECK(c.out == "100\t2\t52900\ttrue\ttrue\t2\n");
  if (saved)
    setenv("OMP_NUM_THREADS", kept.c_str(), 1);
  else
    unsetenv("OMP_NUM_THREADS");
}

TEST_CASE("lpm asks glibc for huge pages and a heap that keeps freed blocks, unless told otherwise") {
  // First touches of a large lattice are page faults, and freed blocks above 32 MiB go back
  // to the kernel (docs/memory.md): lpm restarts itself with these tunables, added to other
  // tunables the user set, and none when the user set a glibc.malloc one.
  const char* saved = std::getenv("GLIBC_TUNABLES");
  const std::string kept = saved ? saved : "";
  const std::string probe = "print(os.getenv('GLIBC_TUNABLES'))\n";
  const std::string ours =
      "glibc.malloc.hugetlb=1:glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1099511627776";
  unsetenv("GLIBC_TUNABLES");
  CHECK(run_lpm({"console"}, probe).out == ours + "\n");
  setenv("GLIBC_TUNABLES", "glibc.rtld.optional_static_tls=2048", 1);
  CHECK(run_lpm({"console"}, probe).out == "glibc.rtld.optional_static_tls=2048:" + ours + "\n");
  setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=0", 1);
  CHECK(run_lpm({"console"}, probe).out == "glibc.malloc.hugetlb=0\n");
  if (saved)
    setenv("GLIBC_TUNABLES", kept.c_str(), 1);
  else
    unsetenv("GLIBC_TUNABLES");
}
