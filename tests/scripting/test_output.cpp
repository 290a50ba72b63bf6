// sim:output and sim:snapshot: the HDF5 file read back with the C API equals what the
// simulation held when it was written, also for a run killed mid-way; snapshots decode.
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <set>

#include "../h5_reader.hpp"
#include "../png_reader.hpp"
#include "engine/io/output_hdf5.hpp"
#include "support.hpp"

using doctest::Approx;
using lpm::scripting::Interpreter;
using lpm::scripting::InterpreterOptions;
using namespace lpm::test;
using lpm::Index;

namespace {

std::vector<double> eval_array(Interpreter& lua, const std::string& expression) {
  const double n = eval(lua, "#(" + expression + ")");
  std::vector<double> v;
  run_ok(lua, "__array = " + expression);
  for (int i = 1; i <= static_cast<int>(n); ++i)
    v.push_back(eval(lua, "__array[" + std::to_string(i) + "]"));
  return v;
}

// Distinct colours, and the share of pixels that are not white.
std::pair<std::size_t, double> colour_stats(const Picture& p) {
  std::set<std::uint32_t> colours;
  std::size_t coloured = 0;
  for (std::size_t i = 0; i + 2 < p.rgb.size(); i += 3) {
    const std::uint32_t c = p.rgb[i] << 16 | p.rgb[i + 1] << 8 | p.rgb[i + 2];
    colours.insert(c);
    if (c != 0xffffff) ++coloured;
  }
  return {colours.size(), static_cast<double>(coloured) / (p.rgb.size() / 3)};
}

}  // namespace

TEST_CASE("output read back from HDF5 equals what was written") {
  TempDir dir;
  const std::string h5 = dir / "plate.h5";
  const std::string script = data_file("notched_plate.lua");
  std::map<std::string, std::vector<double>> field;  // sim:get(name) at the end of the run
  std::vector<double> tip;
  double time = 0, dt = 0, kinetic = 0, strain = 0, work = 0, length = 0, reaction = 0;
  double path_length = 0, speed_fit = 0;
  Index steps = 0, particles = 0;
  {
    InterpreterOptions options;
    options.params = {{"out", h5}};
    options.quiet = true;
    Interpreter lua(options);
    std::string error;
    REQUIRE_MESSAGE(lua.run_file(script, &error), error);
    for (const std::string name : {"reference_position", "displacement", "damage", "stress"})
      field[name] = eval_array(lua, "sim:get('" + name + "')");
    tip = eval_array(lua, "crack:tip()");
    time = eval(lua, "sim.time");
    dt = eval(lua, "sim.dt");
    steps = static_cast<Index>(eval(lua, "sim.step_count"));
    particles = static_cast<Index>(eval(lua, "sim.particles"));
    kinetic = eval(lua, "sim:energy().kinetic");
    strain = eval(lua, "sim:energy().strain");
    work = eval(lua, "sim:energy().external_work");
    length = eval(lua, "crack:length()");
    path_length = eval(lua, "crack:path_length()");
    speed_fit = eval(lua, "crack:speed()");
    reaction = eval(lua, "pull:value()");
  }                      // the state closes, and the file with it
  REQUIRE(steps == 37);  // ceil(8 us / dt): t_end of the demo case
  Reader file(h5);

  // Root attributes.
  CHECK(file.attribute("/", "dim") == 2);
  CHECK(file.text_attribute("/", "model") == "plane_stress");
  CHECK(file.attribute("/", "spacing") == 1e-3);
  CHECK(file.attribute("/", "thickness") == 0.01);
  CHECK(file.attribute("/", "E") == 32e9);
  CHECK(file.attribute("/", "nu") == 0.2);
  CHECK(file.attribute("/", "rho") == 2450);
  CHECK(file.attribute("/", "strength") == 3e6);
  CHECK(file.attribute("/", "fracture_energy") == 3.0);
  CHECK(file.attribute("/", "dt") == dt);
  CHECK(file.text_attribute("/", "script") == script);
  CHECK(file.text_attribute("/", "parameters") == "out=" + h5);
  CHECK(file.text_attribute("/", "version") == LPM_VERSION);

  // Reference positions, N x 2.
  CHECK(file.shape("/particles/reference_position") == std::vector<hsize_t>{hsize_t(particles), 2});
  CHECK(file.values("/particles/reference_position") == field["reference_position"]);

  // Series: rows every 10 steps (the default series_every = 10 dt) and one at the end of the
  // run: steps 0, 10, 20, 30, 37. Every column has that length.
  const std::vector<double> t = file.values("/series/time");
  REQUIRE(t.size() == 5);
  for (int k = 0; k < 4; ++k) CHECK(t[k] == Approx(10 * k * dt).epsilon(1e-12));
  CHECK(t[4] == time);
  for (const char* name : {"kinetic_energy", "strain_energy", "external_work", "dissipated_energy",
                           "crack/notch/speed", "crack/notch/length", "crack/notch/path_length",
                           "crack/notch/speed_fit", "reaction/top"})
    CHECK_MESSAGE(file.shape(std::string("/series/") + name) == std::vector<hsize_t>{5}, name);
  CHECK(file.shape("/series/crack/notch/tip") == std::vector<hsize_t>{5, 2});
  // The last row holds the final state.
  CHECK(file.values("/series/kinetic_energy")[4] == kinetic);
  CHECK(file.values("/series/strain_energy")[4] == strain);
  CHECK(file.values("/series/external_work")[4] == work);
  CHECK(file.values("/series/crack/notch/length")[4] == length);
  CHECK(file.values("/series/crack/notch/path_length")[4] == path_length);
  CHECK(file.values("/series/crack/notch/speed_fit")[4] == speed_fit);
  CHECK(file.values("/series/dissipated_energy")[4] == Approx(3.0 * length));  // Gf x length
  CHECK(file.values("/series/reaction/top")[4] == reaction);
  CHECK(file.values("/series/crack/notch/tip")[8] == tip[0]);
  CHECK(file.values("/series/crack/notch/tip")[9] == tip[1]);
  CHECK(file.values("/series/kinetic_energy")[0] == 0.0);  // from rest

  // Frames every t_end / 4 = 2 us: steps ceil(k 2 us / dt) = 0, 10, 19, 28, 37.
  const Index frame_steps[] = {0, 10, 19, 28, 37};
  for (int k = 0; k < 5; ++k) {
    const std::string frame = "/fields/" + std::to_string(k);
    CHECK(file.attribute(frame, "step") == frame_steps[k]);
    CHECK(file.attribute(frame, "time") == Approx(frame_steps[k] * dt).epsilon(1e-12));
  }
  CHECK_FALSE(file.exists("/fields/5"));
  CHECK(file.values("/fields/4/displacement") == field["displacement"]);
  CHECK(file.values("/fields/4/damage") == field["damage"]);
  CHECK(file.values("/fields/4/stress") == field["stress"]);
  CHECK(file.shape("/fields/4/stress") == std::vector<hsize_t>{hsize_t(particles), 3});
  CHECK(file.shape("/fields/0/velocity") == std::vector<hsize_t>{hsize_t(particles), 2});

  // sim:summary's attributes.
  CHECK(file.attribute("/summary", "crack_length") == length);
  CHECK(file.attribute("/summary", "steps") == 37);

  // The XDMF sidecar beside it names every frame.
  const std::string xmf = read_file(dir / "plate.xmf");
  CHECK(contains(xmf, "plate.h5:/fields/4/damage"));
  CHECK(contains(xmf, "CollectionType=\"Temporal\""));
}

TEST_CASE("output options: fields, series_every, no frames") {
  TempDir dir;
  {
    Interpreter lua;
    run_ok(lua, std::string(kSmallBody) +
                    "sim = lpm.simulation{body = body}"
                    " sim:output{file = '" +
                    dir / "a.h5" +
                    "', fields = {'damage'}, every = 4 * sim.dt,"
                    " series_every = 3 * sim.dt}"
                    " s2 = lpm.simulation{body = body}"
                    " s2:output{file = '" +
                    dir / "b.h5" +
                    "', fields = {}} s2:step(25)"
                    " sim:step(12)");
    CHECK(eval_string(lua, "sim.output_file") == dir / "a.h5");
  }  // closes the files
  Reader a(dir / "a.h5");
  // sim:step adds no end-of-run row: rows at steps 0, 3, 6, 9, 12; frames at 0, 4, 8, 12.
  CHECK(a.shape("/series/time") == std::vector<hsize_t>{5});
  CHECK(a.exists("/fields/3/damage"));
  CHECK_FALSE(a.exists("/fields/3/velocity"));
  CHECK_FALSE(a.exists("/fields/4"));
  Reader b(dir / "b.h5");
  CHECK(b.shape("/series/time") == std::vector<hsize_t>{3});  // steps 0, 10, 20
  CHECK_FALSE(b.exists("/fields/0"));
}

TEST_CASE("one writer per output file: a second is refused, a dropped simulation lets go") {
  TempDir dir;
  const std::string file = dir / "one.h5";
  Interpreter lua;
  run_ok(lua, std::string(kSmallBody) + "sim = lpm.simulation{body = body}"
                                        " sim:output{file = '" + file + "', fields = {}} sim:step(3)");
  // A second simulation of this script on the same file, while the first still writes it.
  const std::string error = run_error(lua, "s2 = lpm.simulation{body = body}"
                                           " s2:output{file = '" + file + "', fields = {}}");
  CHECK(contains(error, "test:1: output file '" + file + "' is already being written by this process"));
  run_ok(lua, "sim:step(2)");  // the first one's file was not touched
  // Once the first is dropped, the file can be written again (collected before opening).
  run_ok(lua, "sim = nil s3 = lpm.simulation{body = body} s3:output{file = '" + file + "', fields = {}} s3:step(1)");
  CHECK(eval_string(lua, "s3.output_file") == file);
}

TEST_CASE("a full disk: one line with the system's reason, no HDF5 dump") {
  // A file-size limit (ulimit -f, 64 blocks of 512 bytes in dash) fails the writes past it as
  // a full disk does (EFBIG instead of ENOSPC); SIGXFSZ is ignored so the write returns it.
  // (A device such as /dev/full is refused before anything is written: next test.)
  TempDir dir;
  write_file(dir / "full.lua", std::string(kSmallBody) +
                                   "sim = lpm.simulation{body = body}\n"
                                   "sim:output{file = 'full.h5', every = sim.dt}\n"
                                   "sim:step(400)\n");
  const std::string command = "cd " + shell_quote(dir.path().string()) +
                              " && trap '' XFSZ && ulimit -f 64 && exec " +
                              shell_quote(LPM_BINARY) + " -q run full.lua 2> err";
  const int raw = std::system(command.c_str());
  CHECK((WIFEXITED(raw) && WEXITSTATUS(raw) == 1));
  const std::string err = read_file(dir / "err");
  CHECK_MESSAGE(contains(err, "full.lua:7: output file 'full.h5': cannot flush: File too large\n"),
                err);
  CHECK_FALSE(contains(err, "HDF5-DIAG"));
  CHECK_FALSE(contains(err, "infinite loop"));
}

namespace {
// A run of the small body that writes out.h5 (or `out`) and then `then` after 3 steps.
std::string colliding_case(const std::string& then) {
  return std::string(kSmallBody) + "sim = lpm.simulation{body = body}\n"
                                   "sim:output{file = lpm.param('out', 'out.h5'), every = sim.dt}\n"
                                   "sim:step(3)\n" + then + "\nsim:step(3)\n";
}
}  // namespace

TEST_CASE("names that collide are refused before anything is written") {
  TempDir dir;
  const auto run = [&](const std::string& script, const std::vector<std::string>& params = {}) {
    std::vector<std::string> args{"-q", "run", script};
    args.insert(args.end(), params.begin(), params.end());
    return run_lpm(args, "", dir.path().string());
  };
  // out= naming the case script itself.
  const std::string script = colliding_case("");
  write_file(dir / "case.lua", script);
  Child c = run("case.lua", {"out=case.lua"});
  CHECK(c.status == 1);
  CHECK_MESSAGE(contains(c.err, "case.lua:6: cannot write output file 'case.lua': it is the case "
                                "script being run: give it another file name\n"), c.err);
  CHECK(read_file(dir / "case.lua") == script);
  // A snapshot or a checkpoint onto the live run file, also through a symlink.
  write_file(dir / "snap.lua", colliding_case("sim:snapshot{field = 'damage', file = 'out.h5'}"));
  c = run("snap.lua");
  CHECK(c.status == 1);
  CHECK_MESSAGE(
      contains(c.err, "snap.lua:8: cannot write snapshot 'out.h5': it is this run's output file"),
      c.err);
  CHECK(read_file(dir / "out.h5").rfind("\x89HDF\r\n\x1a\n", 0) == 0);  // still the run file
  fs::create_symlink("out.h5", dir.path() / "link.h5");
  write_file(dir / "ckpt.lua", colliding_case("sim:checkpoint('link.h5')"));
  c = run("ckpt.lua");
  CHECK(c.status == 1);
  CHECK_MESSAGE(contains(c.err, "ckpt.lua:8: cannot write checkpoint 'link.h5': it is the same "
                                "file as this run's output file, 'out.h5'"),
                c.err);
  CHECK(fs::is_symlink(dir.path() / "link.h5"));
  // The sidecar is a file of the run too, and so is checkpoint_every's checkpoint.
  write_file(dir / "xmf.lua", colliding_case("sim:snapshot{field = 'damage', file = 'out.xmf'}"));
  c = run("xmf.lua");
  CHECK(c.status == 1);
  CHECK(contains(c.err, "cannot write snapshot 'out.xmf': it is this run's XDMF sidecar of "
                        "output file 'out.h5'"));
  write_file(dir / "every.lua", std::string(kSmallBody) +
                                    "sim = lpm.simulation{body = body}\n"
                                    "sim:output{file = 'run.h5', fields = {},"
                                    " checkpoint_every = sim.dt, checkpoint = 'run.xmf'}\n");
  c = run("every.lua");
  CHECK(c.status == 1);
  CHECK_MESSAGE(contains(c.err, "every.lua:6: cannot write XDMF sidecar 'run.xmf' of output file "
                                "'run.h5': it is this run's checkpoint"),
                c.err);
  CHECK_FALSE(fs::exists(dir / "run.h5"));  // refused before the run file was created
}

TEST_CASE("two runs whose files differ only in their extension do not share the sidecar") {
  TempDir dir;
  // Another run (this test process) writes a.h5, and with it a.xmf.
  lpm::OutputMeta meta;
  meta.model = "plane_stress";
  const lpm::Vec x = lpm::Vec::Zero(4);
  lpm::OutputFile other(dir / "a.h5", meta, x);
  const double d[2] = {0.0, 1.0};
  other.write_fields(0.0, 0, {{"damage", d, 2, 1}});
  const std::string sidecar = read_file(dir / "a.xmf");
  write_file(dir / "case.lua", colliding_case(""));
  const Child c = run_lpm({"-q", "run", "case.lua", "out=a"}, "", dir.path().string());
  CHECK(c.status == 1);
  CHECK_MESSAGE(contains(c.err, "case.lua:6: XDMF sidecar 'a.xmf' is being written by another run "
                                "(process " + std::to_string(::getpid()) +
                                    "), as its XDMF sidecar '"),
                c.err);
  CHECK(read_file(dir / "a.xmf") == sidecar);
  CHECK_FALSE(fs::exists(dir / "a"));
}

TEST_CASE("a device or a FIFO is no output: refused, and left as it was") {
  TempDir dir;
  // A device node made here, never in /dev: mknod needs root.
  if (::geteuid() == 0 && ::mknod((dir / "full").c_str(), S_IFCHR | 0666, ::makedev(1, 7)) == 0) {
    write_file(dir / "dev.lua", colliding_case("sim:checkpoint('full')"));
    Child c = run_lpm({"-q", "run", "dev.lua"}, "", dir.path().string());
    CHECK(c.status == 1);
    CHECK_MESSAGE(contains(c.err, "dev.lua:8: cannot write checkpoint 'full': it is a character "
                                  "device, not a regular file"),
                  c.err);
    c = run_lpm({"-q", "run", "dev.lua", "out=full"}, "", dir.path().string());
    CHECK(c.status == 1);
    CHECK(contains(c.err, "dev.lua:6: cannot write output file 'full': it is a character device"));
    struct stat st {};
    REQUIRE(::stat((dir / "full").c_str(), &st) == 0);
    CHECK(S_ISCHR(st.st_mode));
    CHECK_FALSE(fs::exists(dir / "full.xmf"));
  } else {
    MESSAGE("skipped the device node: mknod needs root (the FIFO runs)");
  }
  // A FIFO (opening it to write would wait for a reader for ever).
  ::mkfifo((dir / "fifo").c_str(), 0644);
  write_file(dir / "fifo.lua", colliding_case(""));
  const Child c = run_lpm({"-q", "run", "fifo.lua", "out=fifo"}, "", dir.path().string());
  CHECK(c.status == 1);
  CHECK_MESSAGE(contains(c.err, "fifo.lua:6: cannot write output file 'fifo': it is a FIFO (named "
                                "pipe), not a regular file"),
                c.err);
}

TEST_CASE("a run killed mid-way leaves a readable file") {
  TempDir dir;
  const std::string script = dir / "killed.lua";
  write_file(script, std::string(kSmallBody) + R"lua(
sim = lpm.simulation{body = body}
sim:output{file = "killed.h5", every = 5 * sim.dt, series_every = sim.dt}
local pid = io.open("/proc/self/stat"):read("n")
sim:on_step(15, function() os.execute("kill -KILL " .. pid) end)
sim:run{t_end = 100 * sim.dt}
)lua");
  const Child child = run_lpm({"run", script}, "", dir.path().string());
  CHECK(child.status == 128 + 9);  // the shell reports the SIGKILL
  Reader file(dir / "killed.h5");
  // One row per step up to step 15 (written before the callback ran), frames at 0, 5, 10, 15.
  CHECK(file.shape("/series/time") == std::vector<hsize_t>{16});
  CHECK(file.shape("/series/kinetic_energy") == std::vector<hsize_t>{16});
  CHECK(file.shape("/series/dissipated_energy") == std::vector<hsize_t>{16});
  CHECK(file.attribute("/fields/3", "step") == 15);
  CHECK(file.values("/fields/3/displacement").size() == 100);
}

TEST_CASE("sim:snapshot writes a PNG that decodes and is not blank") {
  TempDir dir;
  InterpreterOptions options;
  options.quiet = true;
  Interpreter lua(options);
  std::string error;
  REQUIRE_MESSAGE(lua.run_file(data_file("notched_plate.lua"), &error), error);
  run_ok(lua, "info = sim:snapshot{field = 'damage', file = '" + dir / "damage.png" + "'}");
  CHECK(eval(lua, "info.vmin") == 0.0);  // damage: always 0..1
  CHECK(eval(lua, "info.vmax") == 1.0);
  Picture damage = decode_png(dir / "damage.png");
  CHECK(damage.width == eval(lua, "info.width"));
  CHECK(damage.height == eval(lua, "info.height"));
  auto [colours, share] = colour_stats(damage);
  CHECK(colours > 10);  // a colour map, not two colours
  CHECK(share > 0.2);   // the plate covers the picture
  run_ok(lua, "s = sim:snapshot{field = 'stress', component = 'yy', file = '" + dir / "syy.png" +
                  "', range = {-1e6, 1e6}, colormap = 'diverging', title = 'stress yy'}");
  CHECK(eval(lua, "s.vmin") == -1e6);
  std::tie(colours, share) = colour_stats(decode_png(dir / "syy.png"));
  CHECK(colours > 10);
  run_ok(lua, "sim:snapshot{field = 'velocity', file = '" + dir / "v.png" + "'}");
  CHECK(colour_stats(decode_png(dir / "v.png")).first > 10);
  // An unwritable picture is an error at the call.
  CHECK(contains(run_error(lua, "sim:snapshot{field = 'damage', file = '/nonexistent-dir/x.png'}"),
                 "test:1: "));

  // 3D: the mid-plane slice.
  run_ok(lua, pushed_cube("0, 0, 0, 0.006, 0.004, 0.005", "x") +
                  "sim3 = lpm.simulation{body = cube} sim3:step(3)");
  run_ok(lua, "i3 = sim3:snapshot{field = 'velocity', component = 'x', file = '" +
                  dir / "slice.png" + "'}");
  const Picture slice = decode_png(dir / "slice.png");
  CHECK(slice.width > 0);
  CHECK(colour_stats(slice).first > 10);
  CHECK(eval(lua, "i3.vmin") <= -1.0);
  run_ok(lua,
         "sim3:snapshot{field = 'damage', slice_z = 0.0001, file = '" + dir / "low.png" + "'}");
}
