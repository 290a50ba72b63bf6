// A property suite over whole runs: random scenes, each a case script built from random
// choices of the API's calls and arguments (extreme materials, options, trackers, run
// lengths) and of the paths it writes to (the run file, its sidecar, checkpoints and
// snapshots named after each other, after the script, after a directory, a FIFO, a device
// node, a symbolic or hard link), run by the lpm executable in a scratch directory. Whatever
// a scene asks, the run must
//   - end within a per-scene timeout (no hang, in set-up or in the run),
//   - not crash (no signal),
//   - leave every file outside its scratch directory, the script, and every node that is not
//     a regular file (FIFO, device, directory) as they were,
//   - exit 0 only if the run reached its t_end and every number it wrote (the output file's
//     datasets, the printed summary) is finite.
// An error is fine; a hang, a crash, a destroyed file or a silent non-result is not.
// The seed is printed; LPM_PROPERTY_SEED=<n> repeats a run of the suite (seed_of_run);
// LPM_PROPERTY_TIMEOUT=<s> sets the per-scene timeout.
#include <doctest/doctest.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "support.hpp"

using namespace lpm::test;

namespace {

struct Rng {
  std::mt19937_64 engine;
  explicit Rng(std::uint64_t seed) : engine(seed) {}
  std::size_t below(std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(engine); }
  bool chance(double p) { return std::uniform_real_distribution<double>(0, 1)(engine) < p; }
  template <class T>
  const T& pick(const std::vector<T>& v) { return v[below(v.size())]; }
  // The pool's first entry (its usual value) most of the time, else any: so that most
  // scenes combine one or two extreme choices with sane ones, and some runs are legal.
  template <class T>
  const T& usual(const std::vector<T>& v) { return chance(0.7) ? v.front() : pick(v); }
};

// The names a scene writes to, all inside its scratch directory (relative to it). Some are
// the run's own files under another role, some are nodes no writer may replace.
const std::vector<std::string> kPaths = {
    "out.h5", "run.h5", "out.xmf", "out.checkpoint.h5", "ck.h5", "snap.png", "case.lua",
    "hard.h5", "alias.h5", "fifo", "devnull", "dir", "missing/x.h5", "./out.h5", "dir/../out.h5"};

// A writer's path: its own name (the first) most of the time, else any of kPaths.
std::string path_for(Rng& r, const std::string& own) { return r.chance(0.6) ? own : r.pick(kPaths); }

// A Lua literal for each kind of value: the usual, the extreme, the absurd.
struct Pools {
  std::vector<std::string> E = {"32e9", "210e9", "1e3", "1e300", "-1", "0"};
  std::vector<std::string> nu = {"0.2", "0.3", "0.25", "1/3", "0.45", "0.4999", "-0.999", "-0.5", "0.5"};
  std::vector<std::string> rho = {"2450", "7800", "1e300", "1e-300", "1"};
  std::vector<std::string> strength = {"3e6", "3e6", "3e5", "1e9", "2e3"};
  std::vector<std::string> Gf = {"3", "22170", "0.01", "1e6"};
  std::vector<std::string> t_end = {"2e-6", "5e-6", "1e-5", "1e13", "1e300", "-1", "0"};
  std::vector<std::string> dt = {"nil", "nil", "nil", "1e-15", "1e-3", "1e-9"};
  std::vector<std::string> velocity = {"0.1", "1", "lpm.ramp(1, 1e-6)", "function(t) return 10 * t end",
                                       "1e3", "1e30"};
  std::vector<std::string> origin = {"{0.002, 0.002}", "{0.002, 0.002}", "{1, 1}", "{0/0, 0}",
                                     "{-0.5, 0.001}"};
  std::vector<std::string> regularization = {"nil", "'energy'", "'paper'"};
};

struct SceneScript {
  std::string text;
  std::string run_file;  // the sim:output file, empty when the scene has none
};

// One scene's script. The body is small (at most a few hundred particles) and every legal
// run is short (a tiny dt comes with a t_end of a few thousand of its steps, or an absurd
// one), so that a timeout can only mean a hang; the choices that matter are the values
// and the paths.
SceneScript scene(Rng& r, bool three_d) {
  SceneScript out_scene;
  Pools p;
  std::ostringstream s;
  const bool damage = r.chance(0.7);
  s << "local mat = lpm.material{E = " << r.usual(p.E) << ", nu = " << r.usual(p.nu)
    << ", rho = " << r.usual(p.rho);
  if (damage) s << ", strength = " << r.usual(p.strength) << ", Gf = " << r.usual(p.Gf);
  s << "}\n";
  if (three_d) {
    s << "local body = lpm.body{lattice = 'cubic', spacing = 1e-3, box = {0, 0, 0, 0.006, 0.005, 0.003},"
         " material = mat}\n";
  } else {
    s << "local body = lpm.body{lattice = 'square', spacing = 1e-3, box = {0, 0, 0.010, 0.006},"
         " thickness = 0.01, model = '" << (r.chance(0.5) ? "plane_stress" : "plane_strain")
      << "', material = mat}\n";
  }
  if (!three_d && r.chance(0.4)) s << "body:precrack{from = {0, 0.003}, to = {0.003, 0.003}}\n";
  s << "local top = body:point_set(function(x, y) return y > 0.0045 end)\n"
       "local bottom = body:point_set(function(x, y) return y < 0.001 end)\n"
       "body:velocity_bc(top, 'y', " << r.usual(p.velocity) << ")\n"
       "body:fix(bottom)\n";
  s << "local sim = lpm.simulation{body = body, damage = " << (damage ? "true" : "false");
  const std::string& dt = r.usual(p.dt);
  if (dt != "nil") s << ", dt = " << dt;
  if (damage) {
    if (const std::string& reg = r.usual(p.regularization); reg != "nil") s << ", regularization = " << reg;
  }
  s << "}\n";
  if (r.chance(0.6))
    s << "local crack = sim:crack_tracker{name = 'c', origin = " << r.usual(p.origin)
      << ", region = function() return true end}\n";
  const std::string out = path_for(r, "out.h5");
  if (r.chance(0.8)) {
    out_scene.run_file = out;
    s << "sim:output{file = '" << out << "', every = 1e-6";
    if (r.chance(0.4)) s << ", checkpoint_every = 2e-6";
    if (r.chance(0.3)) s << ", checkpoint = '" << path_for(r, "ck.h5") << "'";
    s << "}\n";
  }
  if (r.chance(0.3)) s << "sim:checkpoint('" << path_for(r, "early.h5") << "')\n";
  const std::string t_end = dt == "1e-15" ? r.pick(std::vector<std::string>{"2e-12", "1e13", "1e300"})
                                           : r.usual(p.t_end);
  s << "local t_end = " << t_end << "\n"
       "sim:run{t_end = t_end}\n";
  if (r.chance(0.5)) s << "sim:snapshot{field = 'damage', file = '" << path_for(r, "snap.png") << "'}\n";
  if (r.chance(0.3)) s << "sim:checkpoint('" << path_for(r, "late.h5") << "')\n";
  s << "local e = sim:energy()\n"
       "sim:summary{kinetic = e.kinetic, strain = e.strain}\n"
       "print(string.format('REACHED %.17g %.17g %.17g', sim.time, t_end, sim.dt))\n";
  out_scene.text = s.str();
  return out_scene;
}

// An HDF5 file begins with this signature (a snapshot is a PNG whatever its name).
bool is_hdf5(const fs::path& file) {
  static const char signature[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  std::ifstream in(file, std::ios::binary);
  char head[8] = {};
  return in.read(head, 8) && std::equal(head, head + 8, signature);
}

// What a node is, to tell whether a run replaced it.
std::string kind_of(const fs::path& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return "absent";
  if (S_ISFIFO(st.st_mode)) return "fifo";
  if (S_ISCHR(st.st_mode)) return "char";
  if (S_ISDIR(st.st_mode)) return "dir";
  if (S_ISLNK(st.st_mode)) return "link";
  return S_ISREG(st.st_mode) ? "file" : "other";
}

// Every numeric dataset of an HDF5 file (a run file or a checkpoint) is finite; false with
// the first offender's name.
bool all_finite(const fs::path& file, std::string& offender) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) {
    offender = "(cannot open)";
    return false;
  }
  struct Ctx {
    std::string bad;
  } ctx;
  H5Ovisit2(
      f, H5_INDEX_NAME, H5_ITER_INC,
      [](hid_t root, const char* name, const H5O_info_t* info, void* data) -> herr_t {
        auto* c = static_cast<Ctx*>(data);
        if (info->type != H5O_TYPE_DATASET) return 0;
        // A checkpoint's tracker state is the tracker's own memory, not a result: it holds
        // NaN for what is not defined yet (the initiation time before the crack starts).
        if (std::string(name).rfind("state/trackers/", 0) == 0) return 0;
        const hid_t d = H5Dopen2(root, name, H5P_DEFAULT);
        const hid_t type = H5Dget_type(d);
        const H5T_class_t cls = H5Tget_class(type);
        if (cls == H5T_FLOAT) {
          const hid_t space = H5Dget_space(d);
          std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
          if (!v.empty() && H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
            c->bad = std::string(name) + " (unreadable)";
          for (double x : v)
            if (!std::isfinite(x) && c->bad.empty()) c->bad = name;
          H5Sclose(space);
        }
        H5Tclose(type);
        H5Dclose(d);
        return c->bad.empty() ? 0 : 1;
      },
      &ctx, H5O_INFO_BASIC);
  H5Fclose(f);
  offender = ctx.bad;
  return offender.empty();
}

// A scratch directory for one scene, with its traps, and a sibling that nothing may touch.
struct Scene {
  fs::path root, work, outside;
  bool devices = false;  // a device node could be made (as root)
  explicit Scene(const fs::path& r) : root(r), work(r / "work"), outside(r / "outside") {
    fs::create_directories(work / "dir");
    fs::create_directories(outside);
    write_file((outside / "sentinel.h5").string(), "sentinel");
    REQUIRE(::mkfifo((work / "fifo").c_str(), 0600) == 0);
    // A null device of our own, never the real /dev/null.
    devices = ::mknod((work / "devnull").c_str(), S_IFCHR | 0600, makedev(1, 3)) == 0;
  }
  void place_script(const std::string& text) {
    write_file((work / "case.lua").string(), text);
    fs::create_hard_link(work / "case.lua", work / "hard.h5");
    fs::create_symlink("out.h5", work / "alias.h5");
  }
};

struct Verdict {
  std::vector<std::string> faults;
  std::string outcome;  // "error", "ok"
};

// Runs one scene and judges it by the properties above.
Verdict judge(const fs::path& dir, const SceneScript& script, int timeout_s) {
  Scene sc(dir);
  sc.place_script(script.text);
  const std::string before_script = read_file((sc.work / "case.lua").string());
  std::string command = "cd " + shell_quote(sc.work.string()) + " && timeout -s KILL " +
                        std::to_string(timeout_s) + " " + shell_quote(LPM_BINARY) +
                        " -q --threads 1 run case.lua < /dev/null > stdout 2> stderr";
  const int raw = std::system(command.c_str());
  const int status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  Verdict v;
  const std::string out = read_file((sc.work / "stdout").string());
  const std::string err = read_file((sc.work / "stderr").string());
  if (status == 137) v.faults.push_back("no end within " + std::to_string(timeout_s) + " s (killed)");
  else if (status >= 128) v.faults.push_back("crashed with signal " + std::to_string(status - 128));
  if (read_file((sc.work / "case.lua").string()) != before_script) v.faults.push_back("the script was changed");
  if (kind_of(sc.work / "case.lua") != "file") v.faults.push_back("the script was replaced");
  if (kind_of(sc.work / "fifo") != "fifo") v.faults.push_back("the FIFO was replaced");
  if (sc.devices && kind_of(sc.work / "devnull") != "char") v.faults.push_back("the device node was replaced");
  if (kind_of(sc.work / "dir") != "dir") v.faults.push_back("the directory was replaced");
  if (kind_of(sc.work / "alias.h5") != "link") v.faults.push_back("the symbolic link was replaced");
  if (read_file((sc.outside / "sentinel.h5").string()) != "sentinel")
    v.faults.push_back("a file outside the scratch directory changed");
  std::size_t outside_entries = 0, root_entries = 0;
  for (auto it = fs::directory_iterator(sc.outside); it != fs::directory_iterator(); ++it) ++outside_entries;
  for (auto it = fs::directory_iterator(sc.root); it != fs::directory_iterator(); ++it) ++root_entries;
  if (outside_entries != 1 || root_entries != 2) v.faults.push_back("a file appeared outside the scratch directory");
  if (status == 0) {
    v.outcome = "ok";
    double t = NAN, t_end = NAN, dt = NAN;
    const auto at = out.find("REACHED ");
    if (at == std::string::npos || std::sscanf(out.c_str() + at, "REACHED %lg %lg %lg", &t, &t_end, &dt) != 3)
      v.faults.push_back("exit 0 without reaching the script's end");
    else if (!(std::isfinite(t) && t >= t_end - 1e-9 * std::abs(t_end)) && t_end > 0)
      v.faults.push_back("exit 0 at t = " + std::to_string(t) + " short of t_end = " + std::to_string(t_end));
    for (const char* word : {"nan", "inf"})
      if (contains(out, std::string(" = ") + word) || contains(out, std::string(" = -") + word))
        v.faults.push_back(std::string("exit 0 with a non-finite summary value (") + word + ")");
    // The run file must be a readable HDF5 file; every HDF5 file the run left (run file,
    // checkpoints) must hold finite numbers. Other names may legally hold a snapshot's PNG.
    if (!script.run_file.empty() && !is_hdf5(sc.work / script.run_file))
      v.faults.push_back("exit 0 but the run file " + script.run_file + " is not an HDF5 file");
    for (const auto& entry : fs::directory_iterator(sc.work)) {
      const fs::path f = entry.path();
      if (kind_of(f) != "file" || !is_hdf5(f)) continue;
      std::string bad;
      if (!all_finite(f, bad)) v.faults.push_back("exit 0 with non-finite data in " + f.filename().string() + ": " + bad);
    }
  } else {
    v.outcome = "error";
    if (status < 128 && err.empty()) v.faults.push_back("a failure with no message");
  }
  if (!v.faults.empty()) v.faults.push_back("stderr: " + err.substr(0, 400));
  return v;
}

// A fixed seed per test, so that CI sees the same scenes each run; LPM_PROPERTY_SEED=<n>
// takes another, LPM_PROPERTY_SEED=random one from the clock (printed either way).
std::uint64_t seed_of_run(std::uint64_t fixed) {
  const char* s = std::getenv("LPM_PROPERTY_SEED");
  if (!s) return fixed;
  if (std::string(s) == "random")
    return static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  return std::strtoull(s, nullptr, 10);
}

void property_run(int scenes, int timeout_s, std::uint64_t fixed_seed) {
  if (const char* t = std::getenv("LPM_PROPERTY_TIMEOUT")) timeout_s = std::atoi(t);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // a file lpm left unreadable is a fault, not noise
  const std::uint64_t seed = seed_of_run(fixed_seed);
  MESSAGE("property suite: " << scenes << " scenes, seed " << seed << " (LPM_PROPERTY_SEED to repeat)");
  Rng r(seed);
  TempDir base;
  int ok = 0, errors = 0;
  for (int i = 0; i < scenes; ++i) {
    const SceneScript script = scene(r, r.chance(0.25));
    const Verdict v = judge(base.path() / std::to_string(i), script, timeout_s);
    (v.outcome == "ok" ? ok : errors)++;
    std::string faults;
    for (const auto& f : v.faults) faults += "\n  " + f;
    INFO("scene ", i, " of seed ", seed, ":\n", script.text);
    CHECK_MESSAGE(v.faults.empty(), faults);
  }
  MESSAGE("property suite: " << ok << " runs ended normally, " << errors << " with an error");
  // Both outcomes occur with these pools: a suite in which every scene fails at once (a
  // broken executable, a broken generator) tests nothing.
  CHECK(ok > 0);
  CHECK(errors > 0);
}

}  // namespace

// The timeout is far above a legal scene's run (well under a second for these bodies) and
// its set-up (the regularisation's band cell: a few seconds at the most), on a loaded machine.
TEST_CASE("property: random scenes end, leave other files alone and exit 0 only with results") {
  property_run(30, 60, 1);
}

TEST_SUITE("stress") {
  TEST_CASE("property: random scenes, the long run") { property_run(300, 60, 2); }
}
