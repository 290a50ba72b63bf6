#include "engine/io/snapshot.hpp"

#include <cairo.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numbers>
#include <vector>

#include "engine/io/output_paths.hpp"

namespace lpm {

namespace {

using Rgb = std::array<std::uint8_t, 3>;

constexpr Rgb kNaN{128, 128, 128};

// matplotlib's viridis and coolwarm sampled at 17 evenly spaced knots, interpolated linearly
// between them (the deviation from the 256-entry tables is below 2/255 per channel).
constexpr Rgb kViridis[17] = {
    {68, 1, 84},    {72, 24, 106},  {71, 45, 123},  {66, 64, 134},  {59, 82, 139},  {51, 99, 141},
    {44, 114, 142}, {38, 130, 142}, {33, 145, 140}, {31, 160, 136}, {40, 174, 128}, {63, 188, 115},
    {94, 201, 98},  {132, 212, 75}, {173, 220, 48}, {216, 226, 25}, {253, 231, 37}};
constexpr Rgb kCoolWarm[17] = {{59, 76, 192},   {78, 104, 216},  {98, 130, 234},  {119, 154, 247},
                               {141, 176, 254}, {163, 194, 254}, {185, 208, 249}, {204, 217, 237},
                               {221, 220, 220}, {236, 211, 197}, {245, 196, 172}, {247, 176, 147},
                               {244, 152, 122}, {235, 125, 98},  {221, 95, 75},   {202, 59, 55},
                               {180, 4, 38}};

// Ticks at 1, 2 or 5 times a power of ten, about target of them over the range.
std::vector<double> nice_ticks(double lo, double hi, int target) {
  const double raw = (hi - lo) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / magnitude;
  const double step = (norm < 1.5 ? 1.0 : norm < 3.0 ? 2.0 : norm < 7.0 ? 5.0 : 10.0) * magnitude;
  std::vector<double> ticks;
  const double slack = 1e-9 * step;  // admit ticks that rounding put just outside
  for (double k = std::ceil((lo - slack) / step); k * step <= hi + slack; k += 1.0) {
    const double v = k * step;
    ticks.push_back(std::abs(v) < slack ? 0.0 : v);
  }
  return ticks;
}

// The fewest significant digits that keep neighbouring tick labels apart.
std::vector<std::string> tick_labels(const std::vector<double>& ticks) {
  std::vector<std::string> labels;
  for (int digits = 2; digits <= 8; ++digits) {
    labels.clear();
    char buffer[32];
    for (double v : ticks) {
      std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
      labels.emplace_back(buffer);
    }
    if (std::adjacent_find(labels.begin(), labels.end()) == labels.end()) break;
  }
  return labels;
}

// Labels of ticks at a 1-2-5 step: fixed point with the decimals the step needs ("0", "2.5"),
// the fewest significant digits (tick_labels) only for very large or small numbers. A
// leading minus is the typographic one (U+2212).
std::vector<std::string> format_ticks(const std::vector<double>& ticks) {
  double largest = 0.0;
  for (double v : ticks) largest = std::max(largest, std::abs(v));
  const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : largest;
  std::vector<std::string> labels;
  if (step >= 1e-4 && largest < 1e6) {
    const int decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(step) - 1e-6)), 0, 4);
    char buffer[48];
    for (double v : ticks) {
      std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
      labels.emplace_back(buffer);
    }
  } else {
    labels = tick_labels(ticks);
  }
  for (std::string& label : labels)
    if (!label.empty() && label[0] == '-') label.replace(0, 1, "\xe2\x88\x92");
  return labels;
}

struct Range {
  double lo, hi;
  ColorMap map;
};

Range colour_range(const SnapshotData& d) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (Index i = 0; i < d.n; ++i) {
    if (std::isnan(d.value[i])) continue;
    lo = std::min(lo, d.value[i]);
    hi = std::max(hi, d.value[i]);
  }
  if (!(lo <= hi)) lo = 0.0, hi = 1.0;  // no finite value
  const bool damage = d.title.rfind("damage", 0) == 0;
  if (!d.vmin && !d.vmax) {
    if (damage) {
      lo = 0.0, hi = 1.0;
    } else if (lo < 0.0 && hi > 0.0 && d.colormap != ColorMap::Sequential) {
      // Symmetric, so that zero falls on the diverging map's neutral centre.
      hi = std::max(-lo, hi), lo = -hi;
    }
  }
  if (d.vmin) lo = *d.vmin;
  if (d.vmax) hi = *d.vmax;
  if (!(hi > lo)) {
    // A constant field: a unit-wide (or relative) range around it keeps the map defined.
    const double half = lo == 0.0 ? 0.5 : 0.5 * std::abs(lo);
    lo -= half, hi += half;
  }
  ColorMap map = d.colormap;
  if (map == ColorMap::Automatic) {
    map = (lo < 0.0 && hi > 0.0) ? ColorMap::Diverging : ColorMap::Sequential;
  }
  return {lo, hi, map};
}

std::string caption(const SnapshotData& d) {
  std::string text = d.title;
  if (std::isfinite(d.time)) {
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%st = %.4g \xc2\xb5s", text.empty() ? "" : "   ",
                  d.time * 1e6);
    text += buffer;
  }
  return text;
}

// The unit of the colour bar, from the start of the title (the field name).
struct Unit {
  const char* field;
  const char* name;  // "" for none
  double scale;      // shown value = SI value * scale
};

constexpr Unit kUnits[] = {
    {"damage", "", 1.0},     {"displacement", "mm", 1e3}, {"reference_position", "mm", 1e3},
    {"position", "mm", 1e3}, {"velocity", "m/s", 1.0},    {"force", "N", 1.0},
    {"stress", "MPa", 1e-6},
};

Unit unit_of(const std::string& title) {
  for (const Unit& unit : kUnits)
    if (title.rfind(unit.field, 0) == 0) return unit;
  return {"", "", 1.0};
}

// "stress yy [MPa]"; damage has no unit but its symbol: "damage D".
std::string colorbar_title(const std::string& title, const Unit& unit) {
  if (std::strcmp(unit.field, "damage") == 0) return title + " D";
  if (unit.name[0] == '\0') return title;
  return title + " [" + unit.name + "]";
}

// The largest 1, 2 or 5 times a power of ten that is at most q (> 0).
double round_down_125(double q) {
  const double magnitude = std::pow(10.0, std::floor(std::log10(q)));
  const double norm = q / magnitude;
  return (norm >= 5.0 ? 5.0 : norm >= 2.0 ? 2.0 : 1.0) * magnitude;
}

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
using Surface = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using Context = std::unique_ptr<cairo_t, ContextDeleter>;

// Antialiased text in one size of Cairo's toy "sans" face, anchored at a point.
class Pen {
 public:
  Pen(cairo_t* cr, double size) : cr_(cr) {
    cairo_select_font_face(cr, "sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, size);
    // Grey antialiasing whatever the system's font configuration (no subpixel colours).
    cairo_font_options_t* options = cairo_font_options_create();
    cairo_font_options_set_antialias(options, CAIRO_ANTIALIAS_GRAY);
    cairo_set_font_options(cr, options);
    cairo_font_options_destroy(options);
    cairo_font_extents_t font;
    cairo_font_extents(cr, &font);
    ascent_ = font.ascent, descent_ = font.descent;
    cairo_text_extents_t digit;
    cairo_text_extents(cr, "0", &digit);
    digit_height_ = digit.height;
  }
  double ascent() const { return ascent_; }
  double descent() const { return descent_; }
  double digit_height() const { return digit_height_; }
  double width(const std::string& s) const {
    cairo_text_extents_t extents;
    cairo_text_extents(cr_, s.c_str(), &extents);
    return extents.x_advance;
  }
  double widest(const std::vector<std::string>& strings) const {
    double w = 0.0;
    for (const std::string& s : strings) w = std::max(w, width(s));
    return w;
  }
  // s with its advance anchored at x by ax (0 left, 0.5 centre, 1 right) and the height of
  // its digits at y by ay (0: y is their top, 0.5 their middle, 1 the baseline).
  void text(double x, double y, const std::string& s, double ax, double ay) const {
    cairo_move_to(cr_, x - ax * width(s), y + (1.0 - ay) * digit_height_);
    cairo_show_text(cr_, s.c_str());
  }

 private:
  cairo_t* cr_;
  double ascent_ = 0.0, descent_ = 0.0, digit_height_ = 0.0;
};

struct Ticks {
  std::vector<double> values;
  std::vector<std::string> labels;
};

// 1-2-5 ticks over [lo, hi] drawn over length_px pixels, about one per wanted_px, fewer until
// neighbours are at least room(label) pixels apart (one tick when even two do not fit).
template <class Room>
Ticks axis_ticks(double lo, double hi, double length_px, double wanted_px, Room room) {
  Ticks crowded;
  for (int target = std::clamp(static_cast<int>(length_px / wanted_px), 1, 8); target >= 1;
       --target) {
    Ticks ticks{nice_ticks(lo, hi, target), {}};
    if (ticks.values.empty()) continue;
    ticks.labels = format_ticks(ticks.values);
    if (ticks.values.size() == 1) return ticks;
    double need = 0.0;
    for (const std::string& label : ticks.labels) need = std::max(need, room(label));
    const double step_px = (ticks.values[1] - ticks.values[0]) / (hi - lo) * length_px;
    if (step_px >= need) return ticks;
    crowded = std::move(ticks);
  }
  if (!crowded.values.empty()) {  // keep the first
    crowded.values.erase(crowded.values.begin() + 1, crowded.values.end());
    crowded.labels.erase(crowded.labels.begin() + 1, crowded.labels.end());
  }
  return crowded;
}

struct PngSink {
  std::FILE* file;
  int error = 0;  // errno of the first failed write
};

cairo_status_t write_chunk(void* closure, const unsigned char* data, unsigned int length) {
  auto* sink = static_cast<PngSink*>(closure);
  if (std::fwrite(data, 1, length, sink->file) != length) {
    if (sink->error == 0) sink->error = errno;
    return CAIRO_STATUS_WRITE_ERROR;
  }
  return CAIRO_STATUS_SUCCESS;
}

void write_png(const std::string& path, cairo_surface_t* surface) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (!file) {
    const int reason = errno;
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    std::error_code ec;
    if (reason == ENOENT && !parent.empty() && !std::filesystem::exists(parent, ec)) {
      throw Error(detail::concat("cannot write snapshot '", path, "': directory '", parent.string(),
                                 "' does not exist"));
    }
    throw Error(detail::concat("cannot write snapshot '", path, "': ", std::strerror(reason)));
  }
  PngSink sink{file};
  const cairo_status_t status = cairo_surface_write_to_png_stream(surface, write_chunk, &sink);
  const bool closed = std::fclose(file) == 0;
  const int close_error = errno;
  if (status != CAIRO_STATUS_SUCCESS || !closed) {
    // Remove the partial picture, but never what is not a regular file (/dev/full).
    std::error_code ec;
    if (std::filesystem::is_regular_file(path, ec)) std::filesystem::remove(path, ec);
    const std::string reason = sink.error != 0                  ? std::strerror(sink.error)
                               : status != CAIRO_STATUS_SUCCESS ? cairo_status_to_string(status)
                                                                : std::strerror(close_error);
    throw Error(detail::concat("cannot write snapshot '", path, "': ", reason));
  }
}

}  // namespace

std::array<std::uint8_t, 3> colormap_rgb(ColorMap map, double t) {
  const Rgb* table = map == ColorMap::Diverging ? kCoolWarm : kViridis;
  const double s = std::clamp(std::isnan(t) ? 0.0 : t, 0.0, 1.0) * 16.0;
  const int k = std::min(15, static_cast<int>(s));
  const double w = s - k;
  Rgb c;
  for (int ch = 0; ch < 3; ++ch) {
    c[ch] = static_cast<std::uint8_t>(std::lround((1.0 - w) * table[k][ch] + w * table[k + 1][ch]));
  }
  return c;
}

std::pair<int, int> SnapshotInfo::pixel_of(double x, double y) const {
  const int i = static_cast<int>(std::lround((x - origin_x) / spacing));
  const int j = static_cast<int>(std::lround((y - origin_y) / spacing));
  // Row 0 is the top of the image; lattice row 0 is the bottom.
  return {plot_left + i * pixels_per_particle + pixels_per_particle / 2,
          plot_top + (cells_y - 1 - j) * pixels_per_particle + pixels_per_particle / 2};
}

// Where everything of a picture goes, in pixels, and what its labels say (lay_out).
struct Layout {
  SnapshotInfo info{};
  Range range{};
  double font{};
  int margin{};
  int gap{};
  int tick_len{};
  int lw{};
  int bar_w{};
  double ascent{};
  double descent{};
  double digit_h{};
  int line{};
  double px_per_mm{};
  double x_lo{};
  double y_lo{};
  Ticks xt{};
  Ticks yt{};
  std::string x_title{};
  std::string y_title{};
  double y_title_span{};
  Unit unit{};
  std::string bar_title{};
  int bar_h{};
  std::vector<double> bar_ticks{};
  std::vector<std::string> bar_labels{};
  std::string scale_label_text{};
  int bar_left{};
  int bar_label_left{};
  std::string caption_text{};
  int label_overhang{};
  int plot_w{};
  int plot_h{};
  int plot_bottom{};
  double x_label_top{};
  double x_title_base{};
  int ppp{};
  // Pixel column of x and row of y [mm] on the axes.
  double tick_x(double v) const { return info.plot_left + (v - x_lo) * px_per_mm; }
  double tick_y(double v) const { return plot_bottom - (v - y_lo) * px_per_mm; }
};

// The lattice cells that the particles occupy, and the pixels per particle.
void place_cells(Layout& L, const std::string& path, const SnapshotData& d) {
  SnapshotInfo& info = L.info;
  double xmin = 0.0, ymin = 0.0, xmax = 0.0, ymax = 0.0;
  for (Index i = 0; i < d.n; ++i) {
    const double px = d.x[i * d.dim], py = d.x[i * d.dim + 1];
    if (i == 0) xmin = xmax = px, ymin = ymax = py;
    xmin = std::min(xmin, px), xmax = std::max(xmax, px);
    ymin = std::min(ymin, py), ymax = std::max(ymax, py);
  }
  const double cells_x = std::round((xmax - xmin) / d.spacing) + 1.0;
  const double cells_y = std::round((ymax - ymin) / d.spacing) + 1.0;
  // 20000 cells is far beyond any run: more means positions that are not on a lattice.
  LPM_REQUIRE(cells_x <= 20000 && cells_y <= 20000, "snapshot '", path, "': the particles span ",
              cells_x, " x ", cells_y, " cells of ", d.spacing, " m; positions off the lattice?");
  info.cells_x = static_cast<int>(cells_x), info.cells_y = static_cast<int>(cells_y);
  info.origin_x = xmin, info.origin_y = ymin;
  const int long_cells = std::max(info.cells_x, info.cells_y);
  // round(1200 / long) keeps the long side within 1200 +- long/2, i.e. 800-1600 px
  // whenever the lattice has at most 800 cells along it.
  info.pixels_per_particle = std::max(1, static_cast<int>(std::lround(1200.0 / long_cells)));
  L.ppp = info.pixels_per_particle;
  L.plot_w = info.cells_x * L.ppp, L.plot_h = info.cells_y * L.ppp;
}

// Sizes that follow the font, which follows the lattice area.
void size_by_font(Layout& L, const Pen& metrics) {
  const double font = L.font;
  L.margin = static_cast<int>(std::lround(0.8 * font));
  L.gap = static_cast<int>(std::lround(0.3 * font));
  L.tick_len = static_cast<int>(std::lround(0.4 * font));
  L.lw = std::max(1, static_cast<int>(std::lround(font / 16.0)));  // lines and ticks
  L.bar_w = static_cast<int>(std::lround(1.1 * font));
  L.ascent = metrics.ascent(), L.descent = metrics.descent();
  L.digit_h = metrics.digit_height();
  L.line = static_cast<int>(std::ceil(L.ascent + L.descent));
}

// Axes in mm, from the outer edges of the lattice cells.
void set_axes(Layout& L, const Pen& metrics, const SnapshotData& d) {
  const double mm = 1e3, font = L.font;
  L.px_per_mm = L.ppp / (d.spacing * mm);
  L.x_lo = (L.info.origin_x - 0.5 * d.spacing) * mm;
  L.y_lo = (L.info.origin_y - 0.5 * d.spacing) * mm;
  const double x_hi = L.x_lo + L.plot_w / L.px_per_mm, y_hi = L.y_lo + L.plot_h / L.px_per_mm;
  L.xt = axis_ticks(L.x_lo, x_hi, L.plot_w, 6.0 * font,
                    [&](const std::string& s) { return metrics.width(s) + font; });
  L.yt = axis_ticks(L.y_lo, y_hi, L.plot_h, 4.0 * font,
                    [&](const std::string&) { return 2.0 * L.digit_h; });
  L.x_title = "x [mm]", L.y_title = "y [mm]";
}

// The colour bar's labels, in its unit.
void label_colour_bar(Layout& L, const SnapshotData& d) {
  L.unit = unit_of(d.title);
  L.info.unit = L.unit.name, L.info.unit_scale = L.unit.scale;
  L.bar_title = colorbar_title(d.title, L.unit);
  L.bar_h = std::max(L.plot_h, 8 * L.line);
  // At most one label per three lines of bar (the 1-2-5 rounding can add half as many again),
  // but at least two labels.
  for (int target = std::clamp(L.bar_h / (3 * L.line), 2, 8);
       L.bar_ticks.size() < 2 && target <= 16; ++target)
    L.bar_ticks = nice_ticks(L.range.lo * L.unit.scale, L.range.hi * L.unit.scale, target);
  L.bar_labels = format_ticks(L.bar_ticks);
}

// The scale bar: a 1-2-5 length in mm of at most a quarter of the lattice's width.
void size_scale_bar(Layout& L) {
  const double mm = 1e3;
  const double scale_mm = round_down_125(L.plot_w / L.px_per_mm / 4.0);
  L.info.scale_bar_length = scale_mm / mm;
  L.info.scale_bar_width = std::max(1, static_cast<int>(std::lround(scale_mm * L.px_per_mm)));
  L.info.scale_bar_height = std::max(2, static_cast<int>(std::lround(0.35 * L.font)));
  char scale_label[48];
  std::snprintf(scale_label, sizeof scale_label, "%g mm", scale_mm);
  L.scale_label_text = std::string(scale_label);
}

// Across: the y axis, the lattice, the colour bar and its labels; the caption's width.
void arrange_across(Layout& L, const Pen& metrics, const SnapshotData& d) {
  SnapshotInfo& info = L.info;
  const double font = L.font;
  const int margin = L.margin, gap = L.gap;
  info.plot_left = margin + L.line + gap +
                   static_cast<int>(std::ceil(metrics.widest(L.yt.labels))) + gap + L.tick_len +
                   L.lw;
  const int plot_right = info.plot_left + L.plot_w;
  const double last_x_label = L.xt.labels.empty() ? 0.0 : metrics.width(L.xt.labels.back());
  L.bar_left = plot_right + L.lw +
               std::max(static_cast<int>(std::lround(1.5 * font)),
                        static_cast<int>(std::ceil(0.5 * last_x_label)) + margin);
  if (L.bar_h > L.plot_h) {
    // The colour bar reaches below the lattice: keep it clear of the x axis and scale bar.
    const double below_right =
        std::max(info.plot_left + 0.5 * (L.plot_w + metrics.width(L.x_title)),
                 info.plot_left + info.scale_bar_width + gap + metrics.width(L.scale_label_text));
    L.bar_left = std::max(L.bar_left, static_cast<int>(std::ceil(below_right)) + 2 * margin);
  }
  L.bar_label_left = L.bar_left + L.bar_w + L.lw + L.tick_len + gap;
  L.caption_text = caption(d);
  const double caption_right = margin + metrics.width(L.caption_text);
  info.width = static_cast<int>(
                   std::ceil(std::max({L.bar_label_left + metrics.widest(L.bar_labels),
                                       L.bar_left + metrics.width(L.bar_title), caption_right}))) +
               margin;
}

// Down: the caption, then the colour bar's title (on the caption's line when they fit), the
// lattice, the x axis and the scale bar.
void arrange_down(Layout& L, const Pen& metrics) {
  SnapshotInfo& info = L.info;
  const int margin = L.margin, gap = L.gap, line = L.line;
  const double caption_right = margin + metrics.width(L.caption_text);
  const bool title_line_free = caption_right + 2 * margin <= L.bar_left;
  // Room below it for the top tick labels, which are centred on the top edge.
  L.label_overhang = static_cast<int>(std::ceil(0.5 * L.digit_h));
  info.plot_top = margin + (title_line_free ? 1 : 2) * line + gap + L.label_overhang;
  L.plot_bottom = info.plot_top + L.plot_h;
  L.x_label_top = L.plot_bottom + L.lw + L.tick_len + gap;
  L.x_title_base = L.x_label_top + L.digit_h + line;
  const int scale_row = static_cast<int>(std::ceil(L.x_title_base + L.descent)) + gap;
  const int scale_row_h = std::max(info.scale_bar_height, static_cast<int>(std::ceil(L.digit_h)));
  info.scale_bar_left = info.plot_left;
  info.scale_bar_top = scale_row + (scale_row_h - info.scale_bar_height) / 2;
  L.y_title_span = std::max<double>(L.plot_h, metrics.width(L.y_title));
  info.height = std::max({scale_row + scale_row_h, info.plot_top + L.bar_h + line / 2,
                          info.plot_top + static_cast<int>(std::ceil(L.y_title_span))}) +
                margin;
  info.colorbar_left = L.bar_left, info.colorbar_top = info.plot_top;
  info.colorbar_width = L.bar_w, info.colorbar_height = L.bar_h;
}

// The picture's layout: sizes follow the font, which follows the lattice area. Left of the
// lattice: the y axis (title, labels, ticks); below it: the x axis and the scale bar; to its
// right: the colour bar with its title above it; the caption on top.
Layout lay_out(const std::string& path, const SnapshotData& d) {
  Layout L;
  L.info.spacing = d.spacing;
  L.range = colour_range(d);
  L.info.vmin = L.range.lo, L.info.vmax = L.range.hi, L.info.colormap = L.range.map;
  place_cells(L, path, d);
  L.font = std::clamp(std::round(std::max(L.plot_w, L.plot_h) / 60.0), 14.0, 32.0);
  Surface scratch(cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1, 1));
  Context measure(cairo_create(scratch.get()));
  const Pen metrics(measure.get(), L.font);
  size_by_font(L, metrics);
  set_axes(L, metrics, d);
  label_colour_bar(L, d);
  size_scale_bar(L);
  arrange_across(L, metrics, d);
  arrange_down(L, metrics);
  return L;
}

// The lattice cells and the colour bar's gradient, written straight into the pixels,
// unblended, so that each has exactly its colour map colour.
void paint_cells(cairo_surface_t* surface_ptr, const Layout& L, const SnapshotData& d) {
  const SnapshotInfo& info = L.info;
  const auto& range = L.range;
  const auto& bar_w = L.bar_w;
  const auto& bar_h = L.bar_h;
  const auto& bar_left = L.bar_left;
  const auto& ppp = L.ppp;
  cairo_surface_flush(surface_ptr);
  unsigned char* pixels = cairo_image_surface_get_data(surface_ptr);
  const int stride = cairo_image_surface_get_stride(surface_ptr);
  auto fill = [&](int x0, int y0, int w, int h, const Rgb& c) {
    const std::uint32_t argb =
        0xff000000u | std::uint32_t(c[0]) << 16 | std::uint32_t(c[1]) << 8 | std::uint32_t(c[2]);
    const int xa = std::max(0, x0), xb = std::min(info.width, x0 + w);
    for (int y = std::max(0, y0); y < std::min(info.height, y0 + h); ++y) {
      auto* row = reinterpret_cast<std::uint32_t*>(pixels + std::ptrdiff_t(y) * stride);
      std::fill(row + xa, row + std::max(xa, xb), argb);
    }
  };
  const double span = range.hi - range.lo;
  for (Index i = 0; i < d.n; ++i) {
    const double v = d.value[i];
    const Rgb c = std::isnan(v) ? kNaN : colormap_rgb(range.map, (v - range.lo) / span);
    const auto [cx, cy] = info.pixel_of(d.x[i * d.dim], d.x[i * d.dim + 1]);
    fill(cx - ppp / 2, cy - ppp / 2, ppp, ppp, c);
  }
  for (int row = 0; row < bar_h; ++row) {
    const double t = bar_h == 1 ? 1.0 : 1.0 - double(row) / (bar_h - 1);
    fill(bar_left, info.plot_top + row, bar_w, 1, colormap_rgb(range.map, t));
  }
  cairo_surface_mark_dirty(surface_ptr);

}

// Frames, ticks and the scale bar: black rectangles on whole pixels, outside the lattice.
// Returns the centre row of each colour bar label.
std::vector<double> draw_frames(cairo_t* cr, const Layout& L) {
  const SnapshotInfo& info = L.info;
  const auto& range = L.range;
  const auto& tick_len = L.tick_len;
  const auto& lw = L.lw;
  const auto& bar_w = L.bar_w;
  const auto& xt = L.xt;
  const auto& yt = L.yt;
  const auto& unit = L.unit;
  const auto& bar_h = L.bar_h;
  const auto& bar_ticks = L.bar_ticks;
  const auto& bar_left = L.bar_left;
  const auto& plot_w = L.plot_w;
  const auto& plot_h = L.plot_h;
  const auto& plot_bottom = L.plot_bottom;
  cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
  auto rect = [&](double x, double y, double w, double h) {
    cairo_rectangle(cr, std::round(x), std::round(y), std::round(w), std::round(h));
  };
  auto frame = [&](int x0, int y0, int w, int h) {
    rect(x0 - lw, y0 - lw, w + 2 * lw, lw);
    rect(x0 - lw, y0 + h, w + 2 * lw, lw);
    rect(x0 - lw, y0, lw, h);
    rect(x0 + w, y0, lw, h);
  };
  frame(info.plot_left, info.plot_top, plot_w, plot_h);
  frame(bar_left, info.plot_top, bar_w, bar_h);
  for (double v : xt.values) rect(L.tick_x(v) - 0.5 * lw, plot_bottom + lw, lw, tick_len);
  for (double v : yt.values)
    rect(info.plot_left - lw - tick_len, L.tick_y(v) - 0.5 * lw, tick_len, lw);
  const double span = range.hi - range.lo;
  std::vector<double> bar_rows;  // the centre of each colour bar label's row
  for (double v : bar_ticks) {
    const double t = (v / unit.scale - range.lo) / span;
    bar_rows.push_back(info.plot_top + std::lround((1.0 - t) * (bar_h - 1)) + 0.5);
    rect(bar_left + bar_w, bar_rows.back() - 0.5 * lw, lw + tick_len, lw);
  }
  rect(info.scale_bar_left, info.scale_bar_top, info.scale_bar_width, info.scale_bar_height);
  cairo_fill(cr);

  return bar_rows;
}

// Tick labels, axis titles, the colour bar's labels and title, the scale bar's label and
// the caption, antialiased.
void draw_text(cairo_t* cr, const Layout& L, const std::vector<double>& bar_rows) {
  const SnapshotInfo& info = L.info;
  const auto& scale_label_text = L.scale_label_text;
  const auto& font = L.font;
  const auto& margin = L.margin;
  const auto& gap = L.gap;
  const auto& tick_len = L.tick_len;
  const auto& lw = L.lw;
  const auto& ascent = L.ascent;
  const auto& descent = L.descent;
  const auto& xt = L.xt;
  const auto& yt = L.yt;
  const auto& x_title = L.x_title;
  const auto& y_title = L.y_title;
  const auto& y_title_span = L.y_title_span;
  const auto& bar_title = L.bar_title;
  const auto& bar_ticks = L.bar_ticks;
  const auto& bar_labels = L.bar_labels;
  const auto& bar_left = L.bar_left;
  const auto& bar_label_left = L.bar_label_left;
  const auto& caption_text = L.caption_text;
  const auto& label_overhang = L.label_overhang;
  const auto& plot_w = L.plot_w;
  const auto& x_label_top = L.x_label_top;
  const auto& x_title_base = L.x_title_base;
  const Pen pen(cr, font);
  for (std::size_t k = 0; k < xt.values.size(); ++k)
    pen.text(L.tick_x(xt.values[k]), x_label_top, xt.labels[k], 0.5, 0.0);
  for (std::size_t k = 0; k < yt.values.size(); ++k)
    pen.text(info.plot_left - lw - tick_len - gap, L.tick_y(yt.values[k]), yt.labels[k], 1.0, 0.5);
  pen.text(info.plot_left + 0.5 * plot_w, x_title_base, x_title, 0.5, 1.0);
  cairo_save(cr);
  cairo_translate(cr, margin + ascent, info.plot_top + 0.5 * y_title_span);
  cairo_rotate(cr, -0.5 * std::numbers::pi);
  pen.text(0.0, 0.0, y_title, 0.5, 1.0);
  cairo_restore(cr);
  for (std::size_t k = 0; k < bar_ticks.size(); ++k)
    pen.text(bar_label_left, bar_rows[k], bar_labels[k], 0.0, 0.5);
  pen.text(bar_left, info.plot_top - label_overhang - gap - descent, bar_title, 0.0, 1.0);
  pen.text(info.scale_bar_left + info.scale_bar_width + gap,
           info.scale_bar_top + 0.5 * info.scale_bar_height, scale_label_text, 0.0, 0.5);
  pen.text(margin, margin + ascent, caption_text, 0.0, 1.0);
}

SnapshotInfo write_png_snapshot(const std::string& path, const SnapshotData& d) {
  LPM_REQUIRE(d.dim == 2 || d.dim == 3, "snapshot '", path, "': dim must be 2 or 3, got ", d.dim);
  LPM_REQUIRE(d.spacing > 0.0, "snapshot '", path, "': spacing must be positive, got ", d.spacing);
  LPM_REQUIRE(d.n >= 0 && (d.n == 0 || (d.x && d.value)), "snapshot '", path,
              "': no positions or values");
  LPM_REQUIRE(!(d.vmin && d.vmax) || *d.vmin < *d.vmax, "snapshot '", path, "': vmin (", *d.vmin,
              ") must be below vmax (", *d.vmax, ")");

  // Before the picture is drawn: a name that collides is refused at once (output_paths.hpp).
  const FileLock lock = lock_for_write(path, "snapshot");
  const Layout L = lay_out(path, d);
  const SnapshotInfo& info = L.info;
  Surface surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, info.width, info.height));
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    throw Error(
        detail::concat("cannot draw snapshot '", path, "' (", info.width, " x ", info.height,
                       " px): ", cairo_status_to_string(cairo_surface_status(surface.get()))));
  }
  Context context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
  cairo_paint(cr);
  paint_cells(surface.get(), L, d);
  draw_text(cr, L, draw_frames(cr, L));
  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS) {
    throw Error(detail::concat("cannot draw snapshot '", path,
                               "': ", cairo_status_to_string(cairo_status(cr))));
  }
  cairo_surface_flush(surface.get());

  write_png(path, surface.get());
  return info;
}

Slice slice_nearest(const Lattice& lattice, const Vec& values, std::optional<double> z) {
  LPM_REQUIRE(lattice.dim() == 3, "slices are of 3D lattices; this one is ", lattice.dim(), "D");
  return slice_nearest(lattice.reference_position(), lattice.spacing(), lattice.box(), values, z);
}

Slice slice_nearest(const Vec& X, double spacing, const std::vector<double>& box, const Vec& values,
                    std::optional<double> z) {
  LPM_REQUIRE(box.size() == 6, "slices are of 3D lattices; this box has ", box.size(), " numbers");
  const Index n = X.size() / 3;
  LPM_REQUIRE(values.size() == n, "slice: ", values.size(), " values for ", n, " particles");
  const double a = spacing;
  const double target = z.value_or(0.5 * (box[2] + box[5]));
  const Index layers = std::max<Index>(1, std::llround((box[5] - box[2]) / a));
  const Index k = std::clamp<Index>(std::llround((target - box[2]) / a - 0.5), 0, layers - 1);
  Slice s;
  s.z = box[2] + (static_cast<double>(k) + 0.5) * a;
  std::vector<Index> picked;
  for (Index p = 0; p < n; ++p)
    if (std::abs(X[p * 3 + 2] - s.z) < 0.25 * a) picked.push_back(p);
  LPM_REQUIRE(!picked.empty(), "no particle in the slice z = ", s.z, " m");
  s.x.resize(static_cast<Index>(picked.size()) * 3);
  s.value.resize(static_cast<Index>(picked.size()));
  for (std::size_t i = 0; i < picked.size(); ++i) {
    s.x.segment(static_cast<Index>(i) * 3, 3) = X.segment(picked[i] * 3, 3);
    s.value[static_cast<Index>(i)] = values[picked[i]];
  }
  return s;
}

}  // namespace lpm
