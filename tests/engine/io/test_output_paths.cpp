// Names that cannot collide (output_paths.hpp): every writer refuses a path that is, or
// resolves to, the case script, another file of this run, a file another lpm run holds, or
// anything but a regular file, before it opens anything; the file that was there is left
// as it was. One test case per class of collision.
#include <doctest/doctest.h>

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "../support.hpp"
#include "engine/dynamics/simulation.hpp"
#include "engine/io/checkpoint.hpp"
#include "engine/io/output_hdf5.hpp"
#include "engine/io/output_paths.hpp"
#include "engine/io/snapshot.hpp"
#include "lock_holder.hpp"

namespace fs = std::filesystem;
using namespace lpm;
using lpm::test::TempDir;

namespace {

doctest::Contains has(const std::string& part) { return doctest::Contains(part.c_str()); }

std::string contents(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

OutputMeta small_meta() {
  OutputMeta meta;
  meta.model = "plane_stress";
  return meta;
}

const Vec& positions() {
  static const Vec x = Vec::LinSpaced(6, 0.0, 5e-3);  // 3 particles in 2D
  return x;
}

// A run file with one frame, so that its sidecar exists too.
OutputFile run_file(const std::string& path) {
  OutputFile out(path, small_meta(), positions());
  const double d[3] = {0.0, 0.5, 1.0};
  out.write_fields(0.0, 0, {{"damage", d, 3, 1}});
  return out;
}

Checkpoint small_checkpoint() {
  static Simulation sim(lpm::test::damaging_plate(6, 1.0));
  return make_checkpoint(sim);
}

SnapshotData one_particle() {
  static const double x[2] = {0.0, 0.0}, value[1] = {1.0};
  return SnapshotData{.x = x, .n = 1, .dim = 2, .value = value, .spacing = 1e-3, .title = "damage"};
}

}  // namespace

TEST_SUITE("output_paths") {

TEST_CASE("the case script is never written, whatever name reaches it") {
  TempDir dir("paths_script");
  const std::string script = dir.file("case.lua"), text = "-- a case\nprint(1)\n";
  std::ofstream(script) << text;
  const PathClaim guard = protect_input_path(script, "the case script being run");
  CHECK_THROWS_WITH_AS(OutputFile(script, small_meta(), positions()),
                       has("cannot write output file '" + script +
                                "': it is the case script being run: give it another file name"),
                       Error);
  // A hard link (the same inode), a symlink and a path through '..' are the same file.
  fs::create_hard_link(script, dir.file("hard.h5"));
  fs::create_symlink("case.lua", dir.file("soft.h5"));
  fs::create_directory(dir.file("sub"));
  for (const std::string& name :
       {dir.file("hard.h5"), dir.file("soft.h5"), dir.file("sub/../case.lua")}) {
    CAPTURE(name);
    CHECK_THROWS_WITH_AS(write_checkpoint(name, small_checkpoint()),
                         has("cannot write checkpoint '" + name +
                             "': it is the same file as the case script being run, '" + script +
                             "'"),
                         Error);
    CHECK_THROWS_WITH_AS(write_png_snapshot(name, one_particle()),
                         has("it is the same file as the case script being run"), Error);
  }
  CHECK(contents(script) == text);
  CHECK(fs::is_symlink(dir.file("soft.h5")));
}

TEST_CASE("another file of this run: run file, sidecar, checkpoint, snapshot") {
  TempDir dir("paths_run");
  const std::string run = dir.file("run.h5"), xmf = dir.file("run.xmf"), ckpt = dir.file("c.h5");
  OutputFile out = run_file(run);
  const std::string before = contents(run), sidecar = contents(xmf);
  CHECK_THROWS_WITH_AS(write_png_snapshot(run, one_particle()),
                       has("cannot write snapshot '" + run + "': it is this run's output file"),
                       Error);
  CHECK_THROWS_WITH_AS(write_checkpoint(run, small_checkpoint()),
                       has("cannot write checkpoint '" + run + "': it is this run's output file"),
                       Error);
  CHECK_THROWS_WITH_AS(write_checkpoint(xmf, small_checkpoint()),
                       has("it is this run's XDMF sidecar of output file '" + run + "'"), Error);
  // 'run' and 'run.h5' share 'run.xmf'.
  CHECK_THROWS_WITH_AS(OutputFile(dir.file("run"), small_meta(), positions()),
                       has("cannot write XDMF sidecar '" + xmf + "' of output file '" +
                                dir.file("run") +
                                "': it is this run's XDMF sidecar of output file '" + run + "'"),
                       Error);
  CHECK_FALSE(fs::exists(dir.file("run")));
  // sim:output's checkpoint: written under its claim, refused to every other writer.
  const PathClaim checkpoint = claim_output_path(ckpt, "checkpoint");
  write_checkpoint(ckpt, small_checkpoint(), {}, &checkpoint);
  CHECK(fs::is_regular_file(ckpt));
  CHECK_THROWS_WITH_AS(write_png_snapshot(ckpt, one_particle()),
                       has("cannot write snapshot '" + ckpt + "': it is this run's checkpoint"),
                       Error);
  CHECK_THROWS_WITH_AS(OutputFile(ckpt, small_meta(), positions()),
                       has("cannot write output file '" + ckpt + "': it is this run's checkpoint"),
                       Error);
  // Nor may a run file's lock be another file of the run.
  const PathClaim on_lock = claim_output_path(dir.file("d.h5.lock"), "checkpoint");
  CHECK_THROWS_WITH_AS(OutputFile(dir.file("d.h5"), small_meta(), positions()),
                       has("cannot write lock file '" + resolve_output_path(dir.file("d.h5")) +
                           ".lock' of this run's output file '" + dir.file("d.h5") +
                           "': it is this run's checkpoint"),
                       Error);
  // The claim is this run's file and no other's: a path it does not cover is checked.
  CHECK_THROWS_WITH_AS(write_checkpoint(run, small_checkpoint(), {}, &checkpoint),
                       has("it is this run's output file"), Error);
  CHECK(contents(run) == before);
  CHECK(contents(xmf) == sidecar);
}

TEST_CASE("a file another lpm run holds: its run file, sidecar and checkpoint are locked") {
  TempDir dir("paths_other");
  const std::string run = dir.file("a.h5"), ckpt = dir.file("a.checkpoint.h5");
  const pid_t other = lpm::test::hold_in_child([&] {
    struct Held {
      OutputFile out;
      PathClaim checkpoint;
    };
    return Held{run_file(run), claim_output_path(ckpt, "checkpoint")};
  });
  const std::string sidecar = contents(dir.file("a.xmf"));
  const std::string by =
      "is being written by another run (process " + std::to_string(other) + "), as";
  // Files that differ only in their extension share the sidecar.
  CHECK_THROWS_WITH_AS(OutputFile(dir.file("a"), small_meta(), positions()),
                       has("XDMF sidecar '" + dir.file("a.xmf") + "' " + by +
                                " its XDMF sidecar '" + dir.file("a.xmf") + "'"),
                       Error);
  CHECK_THROWS_WITH_AS(write_checkpoint(ckpt, small_checkpoint()),
                       has("checkpoint '" + ckpt + "' " + by + " its checkpoint '" + ckpt + "'"),
                       Error);
  CHECK_THROWS_WITH_AS(write_png_snapshot(run, one_particle()),
                       has("snapshot '" + run + "' " + by + " its output file '" + run + "'"),
                       Error);
  // Through a symlink: the lock sits beside the resolved path.
  fs::create_symlink("a.h5", dir.file("link.h5"));
  CHECK_THROWS_WITH_AS(OutputFile(dir.file("link.h5"), small_meta(), positions()),
                       has(by), Error);
  CHECK(contents(dir.file("a.xmf")) == sidecar);
  CHECK_FALSE(fs::exists(ckpt));
  lpm::test::kill_child(other);
}

TEST_CASE("anything but a regular file is refused, and no rename replaces it") {
  TempDir dir("paths_kind");
  // A FIFO: the checkpoint's rename would have replaced it, a probe open would block.
  const std::string fifo = dir.file("fifo");
  REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
  CHECK_THROWS_WITH_AS(write_checkpoint(fifo, small_checkpoint()),
                       has("cannot write checkpoint '" + fifo +
                                "': it is a FIFO (named pipe), not a regular file"),
                       Error);
  CHECK_THROWS_WITH_AS(OutputFile(fifo, small_meta(), positions()), has("it is a FIFO"), Error);
  struct stat st {};
  REQUIRE(::stat(fifo.c_str(), &st) == 0);
  CHECK(S_ISFIFO(st.st_mode));
  // A socket and a directory.
  const std::string sock = dir.file("sock");
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, sock.c_str(), sizeof address.sun_path - 1);
  REQUIRE(::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0);
  CHECK_THROWS_WITH_AS(write_checkpoint(sock, small_checkpoint()), has("it is a socket"), Error);
  CHECK_THROWS_WITH_AS(write_png_snapshot(sock, one_particle()), has("it is a socket"), Error);
  ::close(fd);
  CHECK(fs::is_socket(sock));
  CHECK_THROWS_WITH_AS(write_checkpoint(dir.file("."), small_checkpoint()),
                       has("it is a directory"), Error);
  // The checkpoint's temporary file is a path it writes too.
  REQUIRE(::mkfifo((dir.file("c.h5") + ".tmp" + std::to_string(::getpid())).c_str(), 0644) == 0);
  CHECK_THROWS_WITH_AS(write_checkpoint(dir.file("c.h5"), small_checkpoint()),
                       has("(its temporary file): it is a FIFO"), Error);
  CHECK_FALSE(fs::exists(dir.file("c.h5")));
  // A device node, made here (never in /dev): mknod needs root.
  const std::string device = dir.file("full");
  if (::geteuid() != 0 || ::mknod(device.c_str(), S_IFCHR | 0666, ::makedev(1, 7)) != 0) {
    MESSAGE("skipped the device node: mknod needs root (the FIFO, socket and directory ran)");
    return;
  }
  CHECK_THROWS_WITH_AS(write_checkpoint(device, small_checkpoint()),
                       has("cannot write checkpoint '" + device +
                                "': it is a character device, not a regular file"),
                       Error);
  CHECK_THROWS_WITH_AS(OutputFile(device, small_meta(), positions()),
                       has("it is a character device"), Error);
  CHECK_THROWS_WITH_AS(write_png_snapshot(device, one_particle()), has("it is a character device"),
                       Error);
  REQUIRE(::stat(device.c_str(), &st) == 0);
  CHECK(S_ISCHR(st.st_mode));
  CHECK_FALSE(fs::exists(dir.file("full.xmf")));
}


TEST_CASE("a symbolic link is written through, and the replaced file keeps the path's form") {
  TempDir dir("paths_links");
  // A checkpoint and a sidecar named by links (one relative, one dangling): the files they
  // lead to are written, the links stay links.
  fs::create_symlink("real.h5", dir.path / "alias.h5");
  fs::create_symlink(dir.path / "chain.h5", dir.path / "first.h5");
  fs::create_symlink("end.h5", dir.path / "chain.h5");
  write_checkpoint(dir.file("alias.h5"), small_checkpoint());
  write_checkpoint(dir.file("first.h5"), small_checkpoint());
  CHECK(fs::is_symlink(dir.path / "alias.h5"));
  CHECK(fs::is_symlink(dir.path / "first.h5"));
  CHECK(fs::is_symlink(dir.path / "chain.h5"));
  CHECK(fs::is_regular_file(dir.path / "real.h5"));
  CHECK(fs::is_regular_file(dir.path / "end.h5"));
  CHECK(read_checkpoint(dir.file("alias.h5")).dt == small_checkpoint().dt);
  // What is replaced: the path as given when it is not a link, relative where it was (a
  // distributed checkpoint's temporary name is resolved by every process in its own working
  // directory, tests/engine/distributed/test_distributed.cpp), and the end of the links.
  CHECK(replaced_file("c.h5") == "c.h5");
  CHECK(replaced_file("sub/../c.h5") == "sub/../c.h5");
  CHECK(replaced_file(dir.file("alias.h5")) == (dir.path / "real.h5").string());
  CHECK(replaced_file(dir.file("first.h5")) == (dir.path / "end.h5").string());
  // A loop of links is refused, and both links stay.
  fs::create_symlink("loop_b", dir.path / "loop_a");
  fs::create_symlink("loop_a", dir.path / "loop_b");
  CHECK_THROWS_WITH_AS(write_checkpoint(dir.file("loop_a"), small_checkpoint()),
                       has("its symbolic links do not end in a file"), Error);
  CHECK(fs::is_symlink(dir.path / "loop_a"));
  CHECK(fs::is_symlink(dir.path / "loop_b"));
}

}  // TEST_SUITE
