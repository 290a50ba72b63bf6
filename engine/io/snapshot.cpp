#include "engine/io/snapshot.hpp"

#include <png.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

namespace lpm {

namespace {

using Rgb = std::array<std::uint8_t, 3>;

constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kFrame{170, 170, 170};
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

// A 5-wide bitmap font: rows 0-6 hold capitals and digits, rows 7-8 descenders; rows left
// out are blank. Characters not in the table are drawn as '?'.
struct Glyph {
  const char* code;  // UTF-8 of the character
  const char* rows[9];
};

// clang-format off
constexpr Glyph kFont[] = {
  {" ", {}},
  {"0", {" ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### "}},
  {"1", {"  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "}},
  {"2", {" ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####"}},
  {"3", {"#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### "}},
  {"4", {"   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # "}},
  {"5", {"#####", "#    ", "#### ", "    #", "    #", "#   #", " ### "}},
  {"6", {"  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### "}},
  {"7", {"#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   "}},
  {"8", {" ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### "}},
  {"9", {" ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  "}},
  {".", {"     ", "     ", "     ", "     ", "     ", " ##  ", " ##  "}},
  {",", {"     ", "     ", "     ", "     ", "     ", " ##  ", " ##  ", "  #  ", " #   "}},
  {"-", {"     ", "     ", "     ", "#####"}},
  {"+", {"     ", "  #  ", "  #  ", "#####", "  #  ", "  #  "}},
  {"=", {"     ", "     ", "#####", "     ", "#####"}},
  {":", {"     ", " ##  ", " ##  ", "     ", " ##  ", " ##  "}},
  {"(", {"   # ", "  #  ", " #   ", " #   ", " #   ", "  #  ", "   # "}},
  {")", {" #   ", "  #  ", "   # ", "   # ", "   # ", "  #  ", " #   "}},
  {"[", {" ### ", " #   ", " #   ", " #   ", " #   ", " #   ", " ### "}},
  {"]", {" ### ", "   # ", "   # ", "   # ", "   # ", "   # ", " ### "}},
  {"/", {"     ", "    #", "   # ", "  #  ", " #   ", "#    "}},
  {"_", {"     ", "     ", "     ", "     ", "     ", "     ", "#####"}},
  {"%", {"##   ", "##  #", "   # ", "  #  ", " #   ", "#  ##", "   ##"}},
  {"*", {"     ", "  #  ", "# # #", " ### ", "# # #", "  #  "}},
  {"!", {"  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "     ", "  #  "}},
  {"?", {" ### ", "#   #", "    #", "   # ", "  #  ", "     ", "  #  "}},
  {"|", {"  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  "}},
  {"'", {"  #  ", "  #  "}},
  {"A", {" ### ", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"}},
  {"B", {"#### ", "#   #", "#   #", "#### ", "#   #", "#   #", "#### "}},
  {"C", {" ### ", "#   #", "#    ", "#    ", "#    ", "#   #", " ### "}},
  {"D", {"#### ", "#   #", "#   #", "#   #", "#   #", "#   #", "#### "}},
  {"E", {"#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#####"}},
  {"F", {"#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#    "}},
  {"G", {" ### ", "#   #", "#    ", "# ###", "#   #", "#   #", " ####"}},
  {"H", {"#   #", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"}},
  {"I", {" ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "}},
  {"J", {"  ###", "   # ", "   # ", "   # ", "   # ", "#  # ", " ##  "}},
  {"K", {"#   #", "#  # ", "# #  ", "##   ", "# #  ", "#  # ", "#   #"}},
  {"L", {"#    ", "#    ", "#    ", "#    ", "#    ", "#    ", "#####"}},
  {"M", {"#   #", "## ##", "# # #", "# # #", "#   #", "#   #", "#   #"}},
  {"N", {"#   #", "#   #", "##  #", "# # #", "#  ##", "#   #", "#   #"}},
  {"O", {" ### ", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "}},
  {"P", {"#### ", "#   #", "#   #", "#### ", "#    ", "#    ", "#    "}},
  {"Q", {" ### ", "#   #", "#   #", "#   #", "# # #", "#  # ", " ## #"}},
  {"R", {"#### ", "#   #", "#   #", "#### ", "# #  ", "#  # ", "#   #"}},
  {"S", {" ####", "#    ", "#    ", " ### ", "    #", "    #", "#### "}},
  {"T", {"#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  "}},
  {"U", {"#   #", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "}},
  {"V", {"#   #", "#   #", "#   #", "#   #", "#   #", " # # ", "  #  "}},
  {"W", {"#   #", "#   #", "#   #", "# # #", "# # #", "# # #", " # # "}},
  {"X", {"#   #", "#   #", " # # ", "  #  ", " # # ", "#   #", "#   #"}},
  {"Y", {"#   #", "#   #", " # # ", "  #  ", "  #  ", "  #  ", "  #  "}},
  {"Z", {"#####", "    #", "   # ", "  #  ", " #   ", "#    ", "#####"}},
  {"a", {"     ", "     ", " ### ", "    #", " ####", "#   #", " ####"}},
  {"b", {"#    ", "#    ", "#### ", "#   #", "#   #", "#   #", "#### "}},
  {"c", {"     ", "     ", " ####", "#    ", "#    ", "#    ", " ####"}},
  {"d", {"    #", "    #", " ####", "#   #", "#   #", "#   #", " ####"}},
  {"e", {"     ", "     ", " ### ", "#   #", "#####", "#    ", " ### "}},
  {"f", {"  ## ", " #   ", " #   ", "#### ", " #   ", " #   ", " #   "}},
  {"g", {"     ", "     ", " ####", "#   #", "#   #", "#   #", " ####", "    #", " ### "}},
  {"h", {"#    ", "#    ", "#### ", "#   #", "#   #", "#   #", "#   #"}},
  {"i", {"  #  ", "     ", " ##  ", "  #  ", "  #  ", "  #  ", " ### "}},
  {"j", {"   # ", "     ", "  ## ", "   # ", "   # ", "   # ", "   # ", "#  # ", " ##  "}},
  {"k", {"#    ", "#    ", "#  # ", "# #  ", "##   ", "# #  ", "#  # "}},
  {"l", {" ##  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "}},
  {"m", {"     ", "     ", "## # ", "# # #", "# # #", "# # #", "# # #"}},
  {"n", {"     ", "     ", "#### ", "#   #", "#   #", "#   #", "#   #"}},
  {"o", {"     ", "     ", " ### ", "#   #", "#   #", "#   #", " ### "}},
  {"p", {"     ", "     ", "#### ", "#   #", "#   #", "#   #", "#### ", "#    ", "#    "}},
  {"q", {"     ", "     ", " ####", "#   #", "#   #", "#   #", " ####", "    #", "    #"}},
  {"r", {"     ", "     ", "# ## ", "##  #", "#    ", "#    ", "#    "}},
  {"s", {"     ", "     ", " ####", "#    ", " ### ", "    #", "#### "}},
  {"t", {" #   ", " #   ", "#### ", " #   ", " #   ", " #  #", "  ## "}},
  {"u", {"     ", "     ", "#   #", "#   #", "#   #", "#  ##", " ## #"}},
  {"v", {"     ", "     ", "#   #", "#   #", "#   #", " # # ", "  #  "}},
  {"w", {"     ", "     ", "#   #", "#   #", "# # #", "# # #", " # # "}},
  {"x", {"     ", "     ", "#   #", " # # ", "  #  ", " # # ", "#   #"}},
  {"y", {"     ", "     ", "#   #", "#   #", "#   #", "#   #", " ####", "    #", " ### "}},
  {"z", {"     ", "     ", "#####", "   # ", "  #  ", " #   ", "#####"}},
  {"\xc2\xb5", {"     ", "     ", "#   #", "#   #", "#   #", "#  ##", "# ## ", "#    ", "#    "}},
};
// clang-format on

constexpr int kGlyphAdvance = 6;  // 5 columns and a gap
constexpr int kLineHeight = 10;   // 9 rows and a gap

// The glyph of the UTF-8 character at text[i]; advances i past it. Unknown -> '?'.
const Glyph& next_glyph(const std::string& text, std::size_t& i) {
  const Glyph* unknown = nullptr;
  for (const Glyph& glyph : kFont) {
    const std::size_t len = std::strlen(glyph.code);
    if (text.compare(i, len, glyph.code) == 0) {
      i += len;
      return glyph;
    }
    if (std::strcmp(glyph.code, "?") == 0) unknown = &glyph;
  }
  // Skip one whole UTF-8 sequence: a lead byte and its continuation bytes.
  ++i;
  while (i < text.size() && (static_cast<unsigned char>(text[i]) & 0xC0) == 0x80) ++i;
  return *unknown;
}

class Image {
 public:
  Image(int width, int height)
      : width_(width), height_(height), pixels_(3 * std::size_t(width) * height, 255) {}

  int width() const { return width_; }
  int height() const { return height_; }
  const std::uint8_t* data() const { return pixels_.data(); }

  void set(int x, int y, const Rgb& c) {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
    std::uint8_t* p = &pixels_[3 * (std::size_t(y) * width_ + x)];
    p[0] = c[0], p[1] = c[1], p[2] = c[2];
  }
  void fill(int x0, int y0, int w, int h, const Rgb& c) {
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) set(x, y, c);
  }
  // A one-pixel outline just outside the rectangle.
  void outline(int x0, int y0, int w, int h, const Rgb& c) {
    fill(x0 - 1, y0 - 1, w + 2, 1, c);
    fill(x0 - 1, y0 + h, w + 2, 1, c);
    fill(x0 - 1, y0, 1, h, c);
    fill(x0 + w, y0, 1, h, c);
  }
  // Text with its cap line at y; each font pixel becomes scale x scale pixels.
  void text(int x, int y, const std::string& s, int scale, const Rgb& c) {
    for (std::size_t i = 0; i < s.size();) {
      const Glyph& glyph = next_glyph(s, i);
      for (int row = 0; row < 9 && glyph.rows[row]; ++row)
        for (int col = 0; col < 5; ++col)
          if (glyph.rows[row][col] == '#') fill(x + col * scale, y + row * scale, scale, scale, c);
      x += kGlyphAdvance * scale;
    }
  }

 private:
  int width_, height_;
  std::vector<std::uint8_t> pixels_;
};

int text_width(const std::string& s, int scale) {
  int glyphs = 0;
  for (std::size_t i = 0; i < s.size(); ++glyphs) next_glyph(s, i);
  return glyphs == 0 ? 0 : (glyphs * kGlyphAdvance - 1) * scale;
}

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

void write_png(const std::string& path, const Image& image) {
  FILE* file = std::fopen(path.c_str(), "wb");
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
  // libpng's simplified API reports errors through the image, with no setjmp in our frames.
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width());
  png.height = static_cast<png_uint_32>(image.height());
  png.format = PNG_FORMAT_RGB;
  const int ok = png_image_write_to_stdio(&png, file, 0, image.data(), 0, nullptr);
  const std::string message = png.message;
  png_image_free(&png);
  const bool closed = std::fclose(file) == 0;
  if (!ok || !closed) {
    std::remove(path.c_str());
    throw Error(detail::concat("cannot write snapshot '", path,
                               "': ", ok ? std::strerror(errno) : message));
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

SnapshotInfo write_png_snapshot(const std::string& path, const SnapshotData& d) {
  LPM_REQUIRE(d.dim == 2 || d.dim == 3, "snapshot '", path, "': dim must be 2 or 3, got ", d.dim);
  LPM_REQUIRE(d.spacing > 0.0, "snapshot '", path, "': spacing must be positive, got ", d.spacing);
  LPM_REQUIRE(d.n >= 0 && (d.n == 0 || (d.x && d.value)), "snapshot '", path,
              "': no positions or values");
  LPM_REQUIRE(!(d.vmin && d.vmax) || *d.vmin < *d.vmax, "snapshot '", path, "': vmin (", *d.vmin,
              ") must be below vmax (", *d.vmax, ")");

  SnapshotInfo info;
  info.spacing = d.spacing;
  const Range range = colour_range(d);
  info.vmin = range.lo, info.vmax = range.hi, info.colormap = range.map;

  // The lattice cells that the particles occupy.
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
  const int ppp = info.pixels_per_particle;
  const int plot_w = info.cells_x * ppp, plot_h = info.cells_y * ppp;

  // Layout: caption above, colour bar and its labels to the right; sizes scale with the font.
  const int scale =
      std::clamp(static_cast<int>(std::lround(std::max(plot_w, plot_h) / 600.0)), 2, 4);
  const int margin = 6 * scale, line = kLineHeight * scale;
  const int bar_w = 12 * scale, tick_len = 3 * scale;
  const int bar_h = std::max(plot_h, 8 * line);
  // At most one label per three lines of bar (the 1-2-5 rounding can add half as many again).
  const std::vector<double> ticks =
      nice_ticks(range.lo, range.hi, std::clamp(bar_h / (3 * line), 2, 8));
  const std::vector<std::string> labels = tick_labels(ticks);
  int label_w = 0;
  for (const std::string& label : labels) label_w = std::max(label_w, text_width(label, scale));
  info.plot_left = margin;
  info.plot_top = margin + line + margin;
  const int bar_left = info.plot_left + plot_w + 4 * margin;
  const int bar_top = info.plot_top;
  const int label_left = bar_left + bar_w + tick_len + scale;
  const std::string caption_text = caption(d);
  info.width =
      std::max(label_left + label_w + margin, margin + text_width(caption_text, scale) + margin);
  // Half a line below the bar for the lowest label, which is centred on its tick.
  info.height = info.plot_top + std::max(plot_h, bar_h) + line / 2 + margin;

  Image image(info.width, info.height);
  image.outline(info.plot_left, info.plot_top, plot_w, plot_h, kFrame);
  const double span = range.hi - range.lo;
  for (Index i = 0; i < d.n; ++i) {
    const double v = d.value[i];
    const Rgb c = std::isnan(v) ? kNaN : colormap_rgb(range.map, (v - range.lo) / span);
    const auto [cx, cy] = info.pixel_of(d.x[i * d.dim], d.x[i * d.dim + 1]);
    image.fill(cx - ppp / 2, cy - ppp / 2, ppp, ppp, c);
  }

  for (int row = 0; row < bar_h; ++row) {
    const double t = bar_h == 1 ? 1.0 : 1.0 - double(row) / (bar_h - 1);
    image.fill(bar_left, bar_top + row, bar_w, 1, colormap_rgb(range.map, t));
  }
  image.outline(bar_left, bar_top, bar_w, bar_h, kBlack);
  const int glyph_h = 7 * scale;
  for (std::size_t k = 0; k < ticks.size(); ++k) {
    const double t = (ticks[k] - range.lo) / span;
    const int y = bar_top + static_cast<int>(std::lround((1.0 - t) * (bar_h - 1)));
    image.fill(bar_left + bar_w, y - scale / 2, tick_len, std::max(1, scale / 2), kBlack);
    image.text(label_left, y - glyph_h / 2, labels[k], scale, kBlack);
  }
  image.text(margin, margin, caption_text, scale, kBlack);

  write_png(path, image);
  return info;
}

}  // namespace lpm
