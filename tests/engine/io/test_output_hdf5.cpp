// The output file is read back with the HDF5 C API, independently of the writer: every value
// written must come back bit for bit, also from a run killed mid-way.
#include <doctest/doctest.h>
#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "../../h5_reader.hpp"
#include "../../text_file.hpp"
#include "../support.hpp"
#include "engine/io/output_hdf5.hpp"
#include "engine/io/xdmf.hpp"

namespace fs = std::filesystem;

using lpm::test::TempDir;

namespace {

using lpm::test::read_text;
using lpm::test::Reader;

unsigned test_seed() {
  const unsigned seed = 20240611u;
  MESSAGE("random seed ", seed);
  return seed;
}

lpm::OutputMeta sample_meta() {
  lpm::OutputMeta meta;
  meta.dim = 2;
  meta.model = "plane_stress";
  meta.spacing = 5e-4;
  meta.thickness = 9e-3;
  meta.E = 190e9;
  meta.nu = 0.3;
  meta.rho = 8000.0;
  meta.strength = 844e6;
  meta.fracture_energy = 22170.0;
  meta.dt = 4.0e-8;
  meta.script = "cases/kalthoff_winkler.lua";
  meta.parameters = "dp=0.0005 t_end=9e-05";
  meta.version = "0.1.0-test";
  return meta;
}

lpm::Vec random_positions(std::mt19937& rng, lpm::Index n, int dim) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  lpm::Vec x(n * dim);
  for (lpm::Index i = 0; i < x.size(); ++i) x[i] = uniform(rng);
  return x;
}

const char* const kSeries[] = {"time", "kinetic_energy", "crack/upper/tip", "crack/upper/speed",
                               "reaction/support"};
const int kWidths[] = {1, 1, 2, 1, 1};
constexpr int kRowWidth = 6;  // sum of kWidths

void declare_series(lpm::OutputFile& out) {
  for (int s = 0; s < 5; ++s) out.add_series(kSeries[s], kWidths[s], s == 0 ? "s" : "");
}

std::vector<std::vector<double>> random_rows(std::mt19937& rng, int count) {
  std::normal_distribution<double> normal;
  std::vector<std::vector<double>> rows(count, std::vector<double>(kRowWidth));
  for (auto& row : rows)
    for (double& v : row) v = normal(rng);
  return rows;
}

// Every series has one row per appended sample, holding exactly what was appended.
void check_series(const Reader& reader, const std::vector<std::vector<double>>& rows) {
  int offset = 0;
  for (int s = 0; s < 5; ++s) {
    const std::string name = std::string("/series/") + kSeries[s];
    CAPTURE(name);
    const std::vector<hsize_t> dims = reader.shape(name);
    REQUIRE(dims.size() == (kWidths[s] == 1 ? 1u : 2u));
    CHECK(dims[0] == rows.size());
    if (kWidths[s] > 1) CHECK(dims[1] == hsize_t(kWidths[s]));
    CHECK(reader.chunked_and_unlimited(name));
    const std::vector<double> values = reader.values(name);
    for (std::size_t r = 0; r < rows.size(); ++r)
      for (int c = 0; c < kWidths[s]; ++c) CHECK(values[r * kWidths[s] + c] == rows[r][offset + c]);
    offset += kWidths[s];
  }
}

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("OutputFile: everything written reads back unchanged") {
  std::mt19937 rng(test_seed());
  TempDir dir("output_roundtrip");
  const std::string path = dir.file("run.h5");
  const lpm::OutputMeta meta = sample_meta();
  const lpm::Index n = 37;
  const lpm::Vec X = random_positions(rng, n, 2);
  const auto rows = random_rows(rng, 7);
  std::normal_distribution<double> normal;
  std::vector<double> damage(n), displacement(2 * n), stress(3 * n);
  for (double& v : damage) v = std::abs(normal(rng));
  for (double& v : displacement) v = normal(rng);
  for (double& v : stress) v = normal(rng) * 1e8;

  {
    lpm::OutputFile out(path, meta, X);
    CHECK(out.path() == path);
    CHECK(out.xdmf_path() == dir.file("run.xmf"));
    declare_series(out);
    CHECK(out.series_width() == kRowWidth);
    for (const auto& row : rows) out.append_series(row.data());
    CHECK(out.series_length() == 7);
    out.write_fields(
        1.5e-6, 10, {{"damage", damage.data(), n, 1}, {"displacement", displacement.data(), n, 2}});
    out.write_fields(3.0e-6, 20, {{"stress", stress.data(), n, 3}});
    CHECK(out.frame_count() == 2);
    out.write_summary("crack_speed_max", 1234.5);
    out.write_summary("status", "completed");
    out.write_summary("crack_speed_max", 1500.25);  // replaces the first value
  }

  Reader reader(path);
  SUBCASE("root attributes") {
    CHECK(reader.attribute_int("/", "dim") == 2);
    CHECK(reader.attribute_int("/", "particles") == n);
    CHECK(reader.attribute_string("/", "model") == "plane_stress");
    CHECK(reader.attribute_double("/", "spacing") == meta.spacing);
    CHECK(reader.attribute_double("/", "thickness") == meta.thickness);
    CHECK(reader.attribute_double("/", "E") == meta.E);
    CHECK(reader.attribute_double("/", "nu") == meta.nu);
    CHECK(reader.attribute_double("/", "rho") == meta.rho);
    CHECK(reader.attribute_double("/", "strength") == meta.strength);
    CHECK(reader.attribute_double("/", "fracture_energy") == meta.fracture_energy);
    CHECK(reader.attribute_double("/", "dt") == meta.dt);
    CHECK(reader.attribute_string("/", "script") == meta.script);
    CHECK(reader.attribute_string("/", "parameters") == meta.parameters);
    CHECK(reader.attribute_string("/", "version") == meta.version);
  }
  SUBCASE("reference positions and particle index") {
    CHECK(reader.shape("/particles/reference_position") == std::vector<hsize_t>{hsize_t(n), 2});
    const std::vector<double> x = reader.values("/particles/reference_position");
    for (lpm::Index i = 0; i < 2 * n; ++i) CHECK(x[i] == X[i]);
    const std::vector<double> index = reader.values("/particles/index");
    REQUIRE(index.size() == std::size_t(n));
    for (lpm::Index i = 0; i < n; ++i) CHECK(index[i] == double(i));
  }
  SUBCASE("series") {
    check_series(reader, rows);
    CHECK(reader.attribute_string("/series/time", "unit") == "s");
    CHECK_FALSE(reader.has_attribute("/series/kinetic_energy", "unit"));
  }
  SUBCASE("field frames") {
    CHECK(reader.attribute_double("/fields/0", "time") == 1.5e-6);
    CHECK(reader.attribute_int("/fields/0", "step") == 10);
    CHECK(reader.attribute_double("/fields/1", "time") == 3.0e-6);
    CHECK(reader.attribute_int("/fields/1", "step") == 20);
    CHECK(reader.shape("/fields/0/damage") == std::vector<hsize_t>{hsize_t(n)});
    CHECK(reader.shape("/fields/0/displacement") == std::vector<hsize_t>{hsize_t(n), 2});
    CHECK(reader.shape("/fields/1/stress") == std::vector<hsize_t>{hsize_t(n), 3});
    CHECK(reader.values("/fields/0/damage") == damage);
    CHECK(reader.values("/fields/0/displacement") == displacement);
    CHECK(reader.values("/fields/1/stress") == stress);
    CHECK_FALSE(reader.exists("/fields/2"));
  }
  SUBCASE("summary") {
    CHECK(reader.attribute_double("/summary", "crack_speed_max") == 1500.25);
    CHECK(reader.attribute_string("/summary", "status") == "completed");
  }
  SUBCASE("XDMF sidecar") {
    const std::string xml = read_text(dir.file("run.xmf"));
    CHECK_FALSE(fs::exists(dir.file("run.xmf.tmp")));
    CHECK(count_of(xml, "<Grid Name=\"frame ") == 2);
    CHECK(count_of(xml, "TopologyType=\"Polyvertex\" NumberOfElements=\"37\"") == 2);
    CHECK(count_of(xml, "GeometryType=\"XY\"") == 2);
    CHECK(count_of(xml, "run.h5:/particles/reference_position") == 2);
    CHECK(count_of(xml, "<Time Value=\"1.5e-06\"/>") == 1);
    CHECK(count_of(xml, "run.h5:/particles/index</DataItem>") == 2);
    CHECK(count_of(xml, "Name=\"damage\" AttributeType=\"Scalar\"") == 1);
    CHECK(count_of(xml, "Name=\"displacement\" AttributeType=\"Vector\"") == 1);
    CHECK(count_of(xml, "Name=\"stress\" AttributeType=\"Matrix\"") == 1);
    CHECK(count_of(xml,
                   "Dimensions=\"37 3\" NumberType=\"Float\" Precision=\"8\" "
                   "Format=\"HDF\">run.h5:/fields/1/stress<") == 1);
  }
}

TEST_CASE("OutputFile: a run stopped mid-way leaves a readable, consistent file") {
  std::mt19937 rng(test_seed());
  TempDir dir("output_stopped");
  const lpm::Vec X = random_positions(rng, 12, 2);
  const auto rows = random_rows(rng, 5);
  const lpm::OutputMeta meta = sample_meta();

  SUBCASE("writer destroyed without any finalisation") {
    const std::string path = dir.file("early.h5");
    {
      lpm::OutputFile out(path, meta, X);
      declare_series(out);
      for (int r = 0; r < 3; ++r) out.append_series(rows[r].data());
    }
    Reader reader(path);
    check_series(reader, {rows.begin(), rows.begin() + 3});
  }

  SUBCASE("process killed by SIGKILL after a few samples") {
    const std::string path = dir.file("killed.h5");
    std::vector<double> damage(12, 0.25);
    std::cout.flush();
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) {
      // Child: no destructor, no H5close, no exit handler runs; only what was flushed stays.
      try {
        lpm::OutputFile out(path, meta, X);
        declare_series(out);
        // Samples after the last frame too: only the flush after each append keeps them.
        for (int r = 0; r < 2; ++r) out.append_series(rows[r].data());
        out.write_fields(1e-6, 3, {{"damage", damage.data(), 12, 1}});
        for (int r = 2; r < 5; ++r) out.append_series(rows[r].data());
        ::raise(SIGKILL);
      } catch (...) {
      }
      ::_exit(3);
    }
    int status = 0;
    REQUIRE(::waitpid(child, &status, 0) == child);
    REQUIRE_MESSAGE(WIFSIGNALED(status), "child exited with status " << WEXITSTATUS(status));
    CHECK(WTERMSIG(status) == SIGKILL);

    Reader reader(path);
    check_series(reader, rows);
    CHECK(reader.values("/fields/0/damage") == damage);
    CHECK(reader.attribute_int("/fields/0", "step") == 3);
    CHECK(fs::exists(dir.file("killed.xmf")));
  }
}

TEST_CASE("OutputFile: an unwritable path is refused with its name and the reason") {
  const lpm::Vec X = lpm::Vec::Zero(4);
  const std::string bad = "/nonexistent-dir/x.h5";
  auto message_of = [](auto&& fn) {
    try {
      fn();
    } catch (const lpm::Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const std::string constructed = message_of([&] { lpm::OutputFile out(bad, sample_meta(), X); });
  CHECK_MESSAGE(constructed.find(bad) != std::string::npos, constructed);
  CHECK_MESSAGE(constructed.find("/nonexistent-dir' does not exist") != std::string::npos,
                constructed);
  const std::string checked = message_of([&] { lpm::OutputFile::check_writable(bad); });
  CHECK(checked == constructed);

  TempDir dir("output_unwritable");
  const std::string is_dir =
      message_of([&] { lpm::OutputFile::check_writable(dir.path.string()); });
  CHECK_MESSAGE(is_dir.find("is a directory") != std::string::npos, is_dir);

  // The check leaves no file behind, and leaves an existing file as it was.
  const std::string fresh = dir.file("fresh.h5");
  lpm::OutputFile::check_writable(fresh);
  CHECK_FALSE(fs::exists(fresh));
  CHECK(fs::is_empty(dir.path));
  const std::string existing = dir.file("existing.h5");
  std::ofstream(existing) << "keep me";
  lpm::OutputFile::check_writable(existing);
  CHECK(read_text(existing) == "keep me");
}

TEST_CASE("OutputFile: an HDF5 failure is an lpm::Error, and HDF5 prints nothing") {
  TempDir dir("output_hdf5_error");
  const std::string path = dir.file("busy.h5");
  { lpm::OutputFile first(path, sample_meta(), lpm::Vec::Zero(4)); }
  // HDF5 refuses to truncate a file that is open in the same process.
  const hid_t open_file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(open_file >= 0);
  const std::string stderr_path = dir.file("stderr.txt");
  std::fflush(stderr);
  const int saved_stderr = ::dup(2);
  const int capture = ::open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ::dup2(capture, 2);
  std::string message = "(no error)";
  try {
    lpm::OutputFile second(path, sample_meta(), lpm::Vec::Zero(4));
  } catch (const lpm::Error& e) {
    message = e.what();
  }
  std::fflush(stderr);
  ::dup2(saved_stderr, 2);
  ::close(saved_stderr);
  ::close(capture);
  H5Fclose(open_file);
  CHECK_MESSAGE(message.find("output file '" + path + "': cannot create the file: ") == 0, message);
  CHECK_MESSAGE(message.find("already open") != std::string::npos, message);
  CHECK(read_text(stderr_path).empty());
}

TEST_CASE("OutputFile: misuse is reported, not written") {
  std::mt19937 rng(test_seed());
  TempDir dir("output_misuse");
  lpm::OutputFile out(dir.file("misuse.h5"), sample_meta(), random_positions(rng, 3, 2));
  out.add_series("time");
  CHECK_THROWS_AS(out.add_series("time"), lpm::Error);
  CHECK_THROWS_AS(out.add_series("time/x"), lpm::Error);
  CHECK_THROWS_AS(out.add_series("/abs"), lpm::Error);
  CHECK_THROWS_AS(out.add_series("a//b"), lpm::Error);
  CHECK_THROWS_AS(out.add_series("w", 0), lpm::Error);
  out.add_series("crack/a/speed");
  CHECK_THROWS_AS(out.add_series("crack/a"), lpm::Error);
  const double row[2] = {0.0, 1.0};
  out.append_series(row);
  CHECK_THROWS_WITH_AS(out.add_series("late"), doctest::Contains("after the first append"),
                       lpm::Error);
  const double values[3] = {1, 2, 3};
  CHECK_THROWS_AS(out.write_fields(0.0, 0, {{"a/b", values, 3, 1}}), lpm::Error);
  CHECK_THROWS_AS(out.write_fields(0.0, 0, {{"a", values, 3, 1}, {"a", values, 3, 1}}), lpm::Error);
  CHECK(out.frame_count() == 0);
  CHECK_THROWS_AS(lpm::OutputFile(
                      dir.file("bad_dim.h5"),
                      [] {
                        lpm::OutputMeta meta = sample_meta();
                        meta.dim = 4;
                        return meta;
                      }(),
                      lpm::Vec::Zero(8)),
                  lpm::Error);
  CHECK_THROWS_AS(lpm::OutputFile(dir.file("bad_size.h5"), sample_meta(), lpm::Vec::Zero(5)),
                  lpm::Error);
}

TEST_CASE("OutputFile: an elastic 3D run keeps NaN for absent strength and G_f") {
  std::mt19937 rng(test_seed());
  TempDir dir("output_elastic3d");
  lpm::OutputMeta meta = sample_meta();
  meta.dim = 3;
  meta.model = "3d";
  meta.strength = meta.fracture_energy = std::numeric_limits<double>::quiet_NaN();
  const lpm::Index n = 8;
  std::vector<double> velocity(3 * n, 1.0), stress(6 * n, 2.0);
  {
    lpm::OutputFile out(dir.file("e.h5"), meta, random_positions(rng, n, 3));
    out.write_fields(0.0, 0,
                     {{"velocity", velocity.data(), n, 3}, {"stress", stress.data(), n, 6}});
  }
  Reader reader(dir.file("e.h5"));
  CHECK(std::isnan(reader.attribute_double("/", "strength")));
  CHECK(std::isnan(reader.attribute_double("/", "fracture_energy")));
  CHECK(reader.shape("/particles/reference_position") == std::vector<hsize_t>{hsize_t(n), 3});
  const std::string xml = read_text(dir.file("e.xmf"));
  CHECK(count_of(xml, "GeometryType=\"XYZ\"") == 1);
  CHECK(count_of(xml, "Name=\"velocity\" AttributeType=\"Vector\"") == 1);
  CHECK(count_of(xml, "Name=\"stress\" AttributeType=\"Matrix\"") == 1);
}

TEST_CASE("XDMF: sidecar names and attribute types") {
  CHECK(lpm::xdmf_path_for("out/run.h5") == "out/run.xmf");
  CHECK(lpm::xdmf_path_for("run.hdf5") == "run.hdf5.xmf");
  CHECK(std::string(lpm::xdmf_attribute_type(1, 2)) == "Scalar");
  CHECK(std::string(lpm::xdmf_attribute_type(2, 2)) == "Vector");
  CHECK(std::string(lpm::xdmf_attribute_type(3, 2)) == "Matrix");  // 2D stress
  CHECK(std::string(lpm::xdmf_attribute_type(3, 3)) == "Vector");
  CHECK(std::string(lpm::xdmf_attribute_type(6, 3)) == "Matrix");  // 3D stress
}
