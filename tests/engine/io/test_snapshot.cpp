// Snapshots are decoded back with libpng and checked where the layout (SnapshotInfo) says
// each particle, the colour bar and the scale bar are; text is only checked to be there.
#include <doctest/doctest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "../../png_reader.hpp"
#include "engine/io/snapshot.hpp"

namespace fs = std::filesystem;

namespace {

using lpm::test::decode_png;
using lpm::test::Picture;
using lpm::test::Rgb;

// A 2D lattice of nx x ny cells of spacing dp, minus a round hole, with value f(x, y).
struct Lattice2D {
  std::vector<double> x, value;
  lpm::Index n = 0;
  // What write_png_snapshot draws of it: the data stay owned by the lattice.
  lpm::SnapshotData snapshot(double spacing, const std::string& title) const {
    return {
        .x = x.data(), .n = n, .dim = 2, .value = value.data(), .spacing = spacing, .title = title};
  }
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

bool dark(const Rgb& c) { return std::max({c[0], c[1], c[2]}) < 100; }

// Dark pixels (text, ticks, frames) in the columns x0 <= x < x1 and rows y0 <= y < y1.
int dark_pixels(const Picture& png, int x0, int y0, int x1, int y1) {
  int count = 0;
  for (int y = std::max(0, y0); y < std::min(png.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(png.width, x1); ++x) count += dark(png.at(x, y));
  return count;
}

// Greys strictly between black and white: the edges of antialiased text.
int grey_pixels(const Picture& png, int x0, int y0, int x1, int y1) {
  int count = 0;
  for (int y = std::max(0, y0); y < std::min(png.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(png.width, x1); ++x) {
      const Rgb c = png.at(x, y);
      count += c[0] == c[1] && c[1] == c[2] && c[0] > 0 && c[0] < 255;
    }
  return count;
}

// The colour bar's gradient: its top row is the map's end, its bottom row the start, all of
// it exact map colours.
void check_colorbar(const Picture& png, const lpm::SnapshotInfo& info) {
  const int x = info.colorbar_left + info.colorbar_width / 2;
  const int top = info.colorbar_top, bottom = top + info.colorbar_height - 1;
  REQUIRE(info.colorbar_width > 0);
  REQUIRE(info.colorbar_height > 1);
  CHECK(info.colorbar_left > info.plot_left + info.cells_x * info.pixels_per_particle);
  CHECK(png.at(x, top) == lpm::colormap_rgb(info.colormap, 1.0));
  CHECK(png.at(x, bottom) == lpm::colormap_rgb(info.colormap, 0.0));
  CHECK(png.at(info.colorbar_left, (top + bottom) / 2) ==
        lpm::colormap_rgb(info.colormap, 1.0 - double((bottom - top) / 2) / (bottom - top)));
  // Labels right of the bar.
  CHECK(dark_pixels(png, info.colorbar_left + info.colorbar_width + 2, top, png.width, bottom + 1) >
        30);
}

// The scale bar: a black bar of a 1-2-5 length in mm, at most a quarter of the lattice wide,
// below the lattice and its axis.
void check_scale_bar(const Picture& png, const lpm::SnapshotInfo& info) {
  const double mm = info.scale_bar_length * 1e3;
  REQUIRE(mm > 0.0);
  const double mantissa = mm / std::pow(10.0, std::floor(std::log10(mm) + 1e-9));
  CHECK((std::abs(mantissa - 1.0) < 1e-9 || std::abs(mantissa - 2.0) < 1e-9 ||
         std::abs(mantissa - 5.0) < 1e-9));
  CHECK(info.scale_bar_length <= 0.25 * info.cells_x * info.spacing * (1 + 1e-12));
  CHECK(info.scale_bar_length > 0.1 * info.cells_x * info.spacing);
  CHECK(info.scale_bar_width ==
        std::lround(info.scale_bar_length / info.spacing * info.pixels_per_particle));
  CHECK(info.scale_bar_top > info.plot_top + info.cells_y * info.pixels_per_particle);
  CHECK(info.scale_bar_top + info.scale_bar_height <= info.height);
  int black = 0;
  for (int y = info.scale_bar_top; y < info.scale_bar_top + info.scale_bar_height; ++y)
    for (int x = info.scale_bar_left; x < info.scale_bar_left + info.scale_bar_width; ++x)
      black += png.at(x, y) == Rgb{0, 0, 0};
  CHECK(black == info.scale_bar_width * info.scale_bar_height);
  // White just beyond its end, then its label.
  const int mid = info.scale_bar_top + info.scale_bar_height / 2;
  CHECK(png.at(info.scale_bar_left + info.scale_bar_width, mid) == Rgb{255, 255, 255});
  CHECK(dark_pixels(png, info.scale_bar_left + info.scale_bar_width + 1,
                    info.scale_bar_top - info.scale_bar_height * 2, png.width,
                    info.scale_bar_top + info.scale_bar_height * 3) > 20);
}

// Tick labels left of and below the lattice area, nothing drawn over it.
void check_axes(const Picture& png, const lpm::SnapshotInfo& info) {
  const int ppp = info.pixels_per_particle;
  const int right = info.plot_left + info.cells_x * ppp;
  const int bottom = info.plot_top + info.cells_y * ppp;
  CHECK(dark_pixels(png, 0, info.plot_top - 10, info.plot_left - 2, bottom + 10) > 50);
  CHECK(dark_pixels(png, info.plot_left - 10, bottom + 2, right + 10, info.scale_bar_top) > 50);
  // The frame: dark just outside each edge of the lattice area, at its middle.
  CHECK(dark(png.at(info.plot_left - 1, (info.plot_top + bottom) / 2)));
  CHECK(dark(png.at(right, (info.plot_top + bottom) / 2)));
  CHECK(dark(png.at((info.plot_left + right) / 2, info.plot_top - 1)));
  CHECK(dark(png.at((info.plot_left + right) / 2, bottom)));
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
  lpm::SnapshotData data = lattice.snapshot(dp, "strain_energy");
  data.time = 12.5e-6;
  const std::string path = temp_png("viridis");
  const lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
  const Picture png = decode_png(path);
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
  // Nothing is drawn over the lattice: each of its pixels is white or a particle's colour.
  std::set<Rgb> field_colours{Rgb{255, 255, 255}};
  for (double v : lattice.value)
    field_colours.insert(
        lpm::colormap_rgb(info.colormap, (v - info.vmin) / (info.vmax - info.vmin)));
  int foreign = 0;
  for (int y = info.plot_top; y < info.plot_top + 30 * 20; ++y)
    for (int x = info.plot_left; x < info.plot_left + 60 * 20; ++x)
      foreign += field_colours.count(png.at(x, y)) == 0;
  CHECK(foreign == 0);

  // The caption above the lattice, in antialiased text (greys at the glyphs' edges).
  CHECK(dark_pixels(png, 0, 0, png.width, info.plot_top - 1) > 100);
  CHECK(grey_pixels(png, 0, 0, png.width, info.plot_top - 1) > 50);
  check_axes(png, info);
  check_colorbar(png, info);
  check_scale_bar(png, info);
  // 60 mm wide: a 10 mm scale bar of 10 cells of 20 px.
  CHECK(info.scale_bar_length == doctest::Approx(10e-3));
  CHECK(info.scale_bar_width == 200);
  CHECK(info.unit == "");  // not a field with a known unit
  // Sensible size: the lattice area plus a margin for axes, labels and the colour bar.
  CHECK(png.width > 1200);
  CHECK(png.width < 1200 + 500);
  CHECK(png.height > 600);
  CHECK(png.height < 600 + 300);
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
  lpm::SnapshotData data = lattice.snapshot(dp, "stress_xx");
  const std::string path = temp_png("diverging");
  const lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
  const Picture png = decode_png(path);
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
  // Stress is labelled in MPa.
  CHECK(info.unit == "MPa");
  CHECK(info.unit_scale == 1e-6);
  check_colorbar(png, info);
  check_scale_bar(png, info);
  check_axes(png, info);
}

TEST_CASE("snapshot: damage has the fixed range 0..1, and limits can be given") {
  const double dp = 1e-3;
  const Lattice2D lattice =
      make_lattice(10, 10, dp, 0.0, [](double x, double) { return x < 5e-3 ? 0.2 : 0.4; });
  lpm::SnapshotData data = lattice.snapshot(dp, "damage");
  const std::string path = temp_png("damage");
  lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
  CHECK(info.vmin == 0.0);
  CHECK(info.vmax == 1.0);
  CHECK(info.colormap == lpm::ColorMap::Sequential);
  const Picture png = decode_png(path);
  const auto [px, py] = info.pixel_of(lattice.x[0], lattice.x[1]);
  CHECK(png.at(px, py) == lpm::colormap_rgb(lpm::ColorMap::Sequential, 0.2));
  CHECK(info.unit == "");
  check_colorbar(png, info);
  // A 10 x 10 lattice keeps the long side near 1200 px: 120 px per particle.
  CHECK(info.pixels_per_particle == 120);
  CHECK(png.width < 1200 + 500);
  CHECK(png.height < 1200 + 300);

  data.title = "velocity_x";
  data.vmin = 0.2;
  data.vmax = 0.4;
  info = lpm::write_png_snapshot(path, data);
  CHECK(info.vmin == 0.2);
  CHECK(info.vmax == 0.4);
  CHECK(info.unit == "m/s");
  fs::remove(path);
}

TEST_CASE("snapshot: the colour bar's unit follows the field at the start of the title") {
  const std::vector<double> x{0.0, 0.0, 1e-3, 0.0}, value{1.0, 2.0};
  lpm::SnapshotData data{.x = x.data(), .n = 2, .dim = 2, .value = value.data(), .spacing = 1e-3};
  const std::string path = temp_png("units");
  const struct {
    const char* title;
    const char* unit;
    double scale;
  } cases[] = {{"damage", "", 1.0},
               {"displacement magnitude", "mm", 1e3},
               {"position x", "mm", 1e3},
               {"reference_position y", "mm", 1e3},
               {"velocity x", "m/s", 1.0},
               {"force y", "N", 1.0},
               {"stress max_principal", "MPa", 1e-6},
               {"stress_xx", "MPa", 1e-6},
               {"my own title", "", 1.0},
               {"", "", 1.0}};
  for (const auto& c : cases) {
    CAPTURE(c.title);
    data.title = c.title;
    const lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
    CHECK(info.unit == c.unit);
    CHECK(info.unit_scale == c.scale);
    // The range stays in SI units whatever the labels show.
    if (std::string(c.title) != "damage") {
      CHECK(info.vmin == 1.0);
      CHECK(info.vmax == 2.0);
    }
  }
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
    const Picture png = decode_png(path);
    fs::remove(path);
    CHECK(info.cells_x == 30);
    CHECK(info.cells_y == 20);
    const auto [px, py] = info.pixel_of(29e-3, 0.0);
    CHECK(png.at(px, py) == lpm::colormap_rgb(lpm::ColorMap::Sequential, 1.0));
    CHECK(info.unit == "mm");
    check_colorbar(png, info);
    check_scale_bar(png, info);
  }
  SUBCASE("more cells than pixels wanted: one pixel per particle") {
    const Lattice2D lattice = make_lattice(2000, 4, 1e-3, 0.0, [](double x, double) { return x; });
    lpm::SnapshotData data = lattice.snapshot(1e-3, "x");
    const std::string path = temp_png("large");
    const lpm::SnapshotInfo info = lpm::write_png_snapshot(path, data);
    const Picture png = decode_png(path);
    fs::remove(path);
    CHECK(info.pixels_per_particle == 1);
    CHECK(png.width >= 2000);
    CHECK(png.width < 2000 + 700);
    // The lattice is 4 px tall; the colour bar keeps a readable height below it.
    CHECK(info.colorbar_height > 100);
    check_colorbar(png, info);
    check_scale_bar(png, info);
    // The x axis: 2 m wide, labelled along its 2000 px.
    CHECK(dark_pixels(png, info.plot_left, info.plot_top + 4 + 20, info.plot_left + 2000,
                      info.scale_bar_top - 2) > 200);
  }
}

TEST_CASE("snapshot: an unwritable path is refused with its name") {
  const std::vector<double> x{0.0, 0.0}, value{1.0};
  lpm::SnapshotData data{
      .x = x.data(), .n = 1, .dim = 2, .value = value.data(), .spacing = 1e-3, .title = "damage"};
  const std::string bad = "/nonexistent-dir/x.png";
  CHECK_THROWS_WITH_AS(lpm::write_png_snapshot(bad, data),
                       doctest::Contains("'/nonexistent-dir/x.png'"), lpm::Error);
  CHECK_THROWS_WITH_AS(lpm::write_png_snapshot(bad, data),
                       doctest::Contains("directory '/nonexistent-dir' does not exist"),
                       lpm::Error);
  // A directory in the way of the file: the system's reason, and the directory stays.
  const std::string dir = temp_png("dir");
  fs::create_directory(dir);
  CHECK_THROWS_WITH_AS(lpm::write_png_snapshot(dir, data),
                       doctest::Contains(("'" + dir + "': ").c_str()), lpm::Error);
  CHECK(fs::is_directory(dir));
  fs::remove(dir);
  data.spacing = 0.0;
  CHECK_THROWS_AS(lpm::write_png_snapshot(temp_png("bad"), data), lpm::Error);
}

TEST_CASE("slice_nearest picks the lattice layer nearest to z, the middle one by default") {
  // 3 x 3 x 4 cells of 1 mm: layers at z = 0.5, 1.5, 2.5, 3.5 mm; the value is each particle's z.
  const double a = 1e-3;
  lpm::Lattice lattice(3, a, {0, 0, 0, 3 * a, 3 * a, 4 * a});
  const lpm::Index n = lattice.count();
  lpm::Vec z(n);
  for (lpm::Index p = 0; p < n; ++p) z[p] = lattice.reference_position()[3 * p + 2];
  const auto check_layer = [&](std::optional<double> at, double expected) {
    const lpm::Slice s = lpm::slice_nearest(lattice, z, at);
    CHECK(s.z == doctest::Approx(expected).epsilon(1e-12));
    REQUIRE(s.value.size() == 9);
    REQUIRE(s.x.size() == 27);
    for (lpm::Index i = 0; i < 9; ++i) {
      CHECK(s.value[i] == doctest::Approx(expected).epsilon(1e-12));
      CHECK(s.x[3 * i + 2] == s.value[i]);  // positions and values of the same particles
    }
  };
  check_layer(std::nullopt, 2.5e-3);  // box middle 2 mm: rounds to the layer above
  check_layer(0.0, 0.5e-3);           // below the box: the lowest layer
  check_layer(1.4e-3, 1.5e-3);
  check_layer(9.0, 3.5e-3);           // above the box: the highest layer
  lattice.remove_particles([&](const double* x) { return x[2] < a; });
  lpm::Vec z2(lattice.count());
  for (lpm::Index p = 0; p < lattice.count(); ++p) z2[p] = lattice.reference_position()[3 * p + 2];
  CHECK_THROWS_WITH_AS(lpm::slice_nearest(lattice, z2, 0.0), doctest::Contains("no particle in the slice"),
                       lpm::Error);
}
