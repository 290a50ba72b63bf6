// A PNG picture of one scalar per particle over a 2D lattice (docs/output.md), drawn with
// Cairo: each particle fills a square block of pixels at its lattice cell, removed particles
// and the background stay white; around the lattice, axes in mm with ticks and labels along
// the bottom and left edges, a scale bar, a colour bar titled with the field and its unit, and
// a caption (field name and time), in antialiased sans text. For 3D runs the caller passes
// the particles of one slice; x and y of each position are used.
#pragma once
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "engine/core/types.hpp"
#include "engine/model/lattice.hpp"

namespace lpm {

enum class ColorMap {
  Automatic,   // Diverging when the colour range spans zero, else Sequential
  Sequential,  // viridis (matplotlib's table, 17 knots)
  Diverging,   // blue - grey - red (Moreland's cool-warm); its grey centre stays distinct
               // from the white of removed particles, which a blue-white-red map would not
};

struct SnapshotData {
  const double* x = nullptr;  // particle-major positions, dim values per particle
  Index n = 0;
  int dim = 2;
  const double* value = nullptr;  // n values; NaN is drawn grey
  double spacing = 0.0;           // lattice spacing Dp [m]: the size of a particle's cell
  // The field name, drawn in the caption and the colour bar's title. The unit comes from its
  // start: damage (none), displacement and position (shown in mm), velocity (m/s), force (N),
  // stress (shown in MPa); any other title gets no unit.
  std::string title{};
  // Colour range. Absent limits come from the data (made symmetric about zero when the
  // data change sign), except for a title starting with "damage", which gets 0..1.
  std::optional<double> vmin{}, vmax{};
  double time = std::numeric_limits<double>::quiet_NaN();  // [s]; in the caption when finite
  ColorMap colormap = ColorMap::Automatic;
};

// Where things landed, for tests and for callers that annotate the picture.
struct SnapshotInfo {
  int width = 0, height = 0;        // image [px]
  int plot_left = 0, plot_top = 0;  // top-left pixel of the lattice area
  int cells_x = 0, cells_y = 0;     // lattice cells across and up
  int pixels_per_particle = 1;
  double origin_x = 0.0, origin_y = 0.0;  // centre of the bottom-left cell [m]
  double spacing = 0.0;
  double vmin = 0.0, vmax = 0.0;             // the colour range used
  ColorMap colormap = ColorMap::Sequential;  // the map used (never Automatic)
  std::string unit{};       // of the colour bar's labels ("MPa", "mm", ...; "" for none)
  double unit_scale = 1.0;  // colour bar label = value [SI] * unit_scale
  // The colour bar's gradient (top row: vmax, bottom row: vmin) [px].
  int colorbar_left = 0, colorbar_top = 0, colorbar_width = 0, colorbar_height = 0;
  // The scale bar: a filled black rectangle [px] that is scale_bar_length [m] long.
  int scale_bar_left = 0, scale_bar_top = 0, scale_bar_width = 0, scale_bar_height = 0;
  double scale_bar_length = 0.0;

  // Centre pixel (column, row) of the cell that holds the point (x, y).
  std::pair<int, int> pixel_of(double x, double y) const;
};

// Writes the picture; the long side of the lattice area is about 800-1600 px (more when the
// lattice has more cells than that: at least one pixel per particle). Throws lpm::Error
// naming the path when it cannot be written, or on inconsistent data.
SnapshotInfo write_png_snapshot(const std::string& path, const SnapshotData& data);

// What a 3D snapshot draws: the particles of the lattice layer nearest to z (default: the
// middle of the box), their reference positions (n x 3) and their values. Throws
// lpm::Error when the layer holds no particle (all removed there).
struct Slice {
  Vec x, value;
  double z = 0.0;  // the layer's height [m]
};
Slice slice_nearest(const Lattice& lattice, const Vec& values, std::optional<double> z);
// The same from the lattice's positions, spacing and box (a distributed run's gathered ones).
Slice slice_nearest(const Vec& X, double spacing, const std::vector<double>& box, const Vec& values,
                    std::optional<double> z);

// The colour of t in [0, 1] (clamped) in a map (Automatic counts as Sequential).
std::array<std::uint8_t, 3> colormap_rgb(ColorMap map, double t);

}  // namespace lpm
