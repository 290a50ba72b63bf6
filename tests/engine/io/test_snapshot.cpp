// Snapshots are decoded back with libpng and checked where the layout says each particle is.
#include <doctest/doctest.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "engine/io/snapshot.hpp"

namespace fs = std::filesystem;

namespace {

using Rgb = std::array<std::uint8_t, 3>;

struct Decoded {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  Rgb at(int x, int y) const {
    const std::uint8_t* p = &rgb[3 * (std::size_t(y) * width + x)];
    return {p[0], p[1], p[2]};
  }
  std::size_t distinct_colours() const {
    std::set<std::uint32_t> colours;
    for (std::size_t i = 0; i < rgb.size(); i += 3)
      colours.insert(rgb[i] << 16 | rgb[i + 1] << 8 | rgb[i + 2]);
    return colours.size();
  }
};

Decoded decode(const std::string& path) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  REQUIRE_MESSAGE(png_image_begin_read_from_file(&image, path.c_str()), image.message);
  image.format = PNG_FORMAT_RGB;
  Decoded out;
  out.width = int(image.width), out.height = int(image.height);
  out.rgb.resize(PNG_IMAGE_SIZE(image));
  REQUIRE_MESSAGE(png_image_finish_read(&image, nullptr, out.rgb.data(), 0, nullptr),
                  image.message);
  return out;
}

// A 2D lattice of nx x ny cells of spacing dp, minus a round hole, with value f(x, y).
struct Lattice2D {
  std::vector<double> x, value;
  lpm::Index n = 0;
};

template <class F>
Lattice2D make_lattice(int nx, int ny, double dp, double hole_radius, F f) {
  Lattice2D lattice;
  const double cx = 0.5 * nx * dp, cy = 0.5 * ny * dp;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = (i + 0.5) * dp, y = (j + 0.5) * dp;
      if (std::hypot(x - cx, y - cy) < hole_radius) continue;
      lattice.x.insert(lattice.x.end(), {x, y});
      lattice.value.push_back(f(x, y));
    }
  lattice.n = lpm::Index(lattice.value.size());
  return lattice;
}

std::string temp_png(const std::string& tag) {
  return (fs::temp_directory_path() /
          ("lpm_test_snapshot_" + tag + "_" + std::to_string(::getpid()) + ".png"))
      .string();
}

}  // namespace

TEST_CASE("snapshot: a positive field is drawn in viridis with its extremes at the ends") {
  const double dp = 1e-3;
  const Lattice2D lattice =
      make_lattice(60, 30, dp, 6e-3, [](double x, double y) { return x + 2 * y; });
  lpm::SnapshotData data{.x = lattice.x.data(),
                         .n = lattice.n,
                         .dim = 2,
                         .value = lattice.value.data(),
                         .spacing = dp,
                         .title = "strain_energy"};
  data.time = 12.5e-6;
  const std::string path = temp_png("viridis");
  const lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
  const Decoded png = decode(path);
  fs::remove(path);

  CHECK(png.width == info.width);
  CHECK(png.height == info.height);
  CHECK(info.colormap == lpm::ColorMap::Sequential);
  // 60 cells on the long side: round(1200/60) = 20 px each.
  CHECK(info.pixels_per_particle == 20);
  CHECK(info.cells_x == 60);
  CHECK(info.cells_y == 30);
  CHECK(png.distinct_colours() > 100);

  const auto [max_i, min_i] = [&] {
    const auto [lo, hi] = std::minmax_element(lattice.value.begin(), lattice.value.end());
    return std::pair{hi - lattice.value.begin(), lo - lattice.value.begin()};
  }();
  const auto top = info.pixel_of(lattice.x[2 * max_i], lattice.x[2 * max_i + 1]);
  const auto bottom = info.pixel_of(lattice.x[2 * min_i], lattice.x[2 * min_i + 1]);
  CHECK(png.at(top.first, top.second) == lpm::colormap_rgb(lpm::ColorMap::Sequential, 1.0));
  CHECK(png.at(bottom.first, bottom.second) == lpm::colormap_rgb(lpm::ColorMap::Sequential, 0.0));
  // matplotlib's viridis ends (rounded to 8 bits).
  CHECK(lpm::colormap_rgb(lpm::ColorMap::Sequential, 1.0) == Rgb{253, 231, 37});
  CHECK(lpm::colormap_rgb(lpm::ColorMap::Sequential, 0.0) == Rgb{68, 1, 84});
  // The max is at the top-right cell, the min at the bottom-left one.
  CHECK(top.first > bottom.first);
  CHECK(top.second < bottom.second);
  // The removed particles at the centre of the hole are white.
  const auto hole = info.pixel_of(30 * dp, 15 * dp);
  CHECK(png.at(hole.first, hole.second) == Rgb{255, 255, 255});
  // Text is drawn in black: the caption and the tick labels.
  int black = 0;
  for (int y = 0; y < info.plot_top; ++y)
    for (int x = 0; x < png.width; ++x) black += png.at(x, y) == Rgb{0, 0, 0};
  CHECK(black > 50);
}

TEST_CASE("snapshot: a signed field uses the diverging map, symmetric about zero") {
  const unsigned seed = 777u;
  MESSAGE("random seed ", seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-0.1, 0.1);
  const double dp = 2e-3;
  Lattice2D lattice =
      make_lattice(40, 100, dp, 0.0, [&](double, double) { return 1.0 + noise(rng); });
  // Exactly one particle at each of -3 and +1 (so the range is +-3), one at zero.
  lattice.value[0] = -3.0;
  lattice.value[1] = 0.0;
  lattice.value[2] = 1.0;
  lpm::SnapshotData data{.x = lattice.x.data(),
                         .n = lattice.n,
                         .dim = 2,
                         .value = lattice.value.data(),
                         .spacing = dp,
                         .title = "stress_xx"};
  const std::string path = temp_png("diverging");
  const lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
  const Decoded png = decode(path);
  fs::remove(path);

  CHECK(info.colormap == lpm::ColorMap::Diverging);
  CHECK(info.vmin == -3.0);
  CHECK(info.vmax == 3.0);
  CHECK(info.pixels_per_particle == 12);  // round(1200/100)
  auto pixel = [&](int k) {
    const auto [px, py] = info.pixel_of(lattice.x[2 * k], lattice.x[2 * k + 1]);
    return png.at(px, py);
  };
  CHECK(pixel(0) == lpm::colormap_rgb(lpm::ColorMap::Diverging, 0.0));
  CHECK(pixel(1) == lpm::colormap_rgb(lpm::ColorMap::Diverging, 0.5));
  // The neutral centre is grey, not the white of the background.
  CHECK(pixel(1) != Rgb{255, 255, 255});
  CHECK(png.distinct_colours() > 10);
}

TEST_CASE("snapshot: damage has the fixed range 0..1, and limits can be given") {
  const double dp = 1e-3;
  const Lattice2D lattice =
      make_lattice(10, 10, dp, 0.0, [](double x, double) { return x < 5e-3 ? 0.2 : 0.4; });
  lpm::SnapshotData data{.x = lattice.x.data(),
                         .n = lattice.n,
                         .dim = 2,
                         .value = lattice.value.data(),
                         .spacing = dp,
                         .title = "damage"};
  const std::string path = temp_png("damage");
  lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
  CHECK(info.vmin == 0.0);
  CHECK(info.vmax == 1.0);
  CHECK(info.colormap == lpm::ColorMap::Sequential);
  const Decoded png = decode(path);
  const auto [px, py] = info.pixel_of(lattice.x[0], lattice.x[1]);
  CHECK(png.at(px, py) == lpm::colormap_rgb(lpm::ColorMap::Sequential, 0.2));

  data.title = "velocity_x";
  data.vmin = 0.2;
  data.vmax = 0.4;
  info = lpm::write_png_snapshot(path, data);
  CHECK(info.vmin == 0.2);
  CHECK(info.vmax == 0.4);
  fs::remove(path);
}

TEST_CASE("snapshot: a 3D slice and a large lattice") {
  SUBCASE("3D positions: x and y are used") {
    std::vector<double> x, value;
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 30; ++i) {
        x.insert(x.end(), {i * 1e-3, j * 1e-3, 7e-3});
        value.push_back(i);
      }
    lpm::SnapshotData data{.x = x.data(),
                           .n = 600,
                           .dim = 3,
                           .value = value.data(),
                           .spacing = 1e-3,
                           .title = "displacement_x"};
    const std::string path = temp_png("slice");
    const lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
    const Decoded png = decode(path);
    fs::remove(path);
    CHECK(info.cells_x == 30);
    CHECK(info.cells_y == 20);
    const auto [px, py] = info.pixel_of(29e-3, 0.0);
    CHECK(png.at(px, py) == lpm::colormap_rgb(lpm::ColorMap::Sequential, 1.0));
  }
  SUBCASE("more cells than pixels wanted: one pixel per particle") {
    const Lattice2D lattice = make_lattice(2000, 4, 1e-3, 0.0, [](double x, double) { return x; });
    lpm::SnapshotData data{.x = lattice.x.data(),
                           .n = lattice.n,
                           .dim = 2,
                           .value = lattice.value.data(),
                           .spacing = 1e-3,
                           .title = "x"};
    const std::string path = temp_png("large");
    const lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
    const Decoded png = decode(path);
    fs::remove(path);
    CHECK(info.pixels_per_particle == 1);
    CHECK(png.width >= 2000);
  }
}

TEST_CASE("snapshot: an unwritable path is refused with its name") {
  const std::vector<double> x{0.0, 0.0}, value{1.0};
  lpm::SnapshotData data{
      .x = x.data(), .n = 1, .dim = 2, .value = value.data(), .spacing = 1e-3, .title = "damage"};
  const std::string bad = "/nonexistent-dir/x.png";
  CHECK_THROWS_WITH_AS(lpm::write_png_snapshot(bad, data),
                       doctest::Contains("'/nonexistent-dir/x.png'"), lpm::Error);
  data.spacing = 0.0;
  CHECK_THROWS_AS(lpm::write_png_snapshot(temp_png("bad"), data), lpm::Error);
}
