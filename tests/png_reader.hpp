// PNG files decoded with libpng's simplified API, for the tests of engine/io (the snapshot
// writer) and scripting/ (sim:snapshot): independent of the writer.
#pragma once
#include <doctest/doctest.h>
#include <png.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <set>
#include <string>
#include <vector>

namespace lpm::test {

using Rgb = std::array<std::uint8_t, 3>;

// 8-bit RGB, row by row from the top.
struct Picture {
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

inline Picture decode_png(const std::string& path) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  REQUIRE_MESSAGE(png_image_begin_read_from_file(&image, path.c_str()), image.message);
  image.format = PNG_FORMAT_RGB;
  Picture out;
  out.width = int(image.width), out.height = int(image.height);
  out.rgb.resize(PNG_IMAGE_SIZE(image));
  REQUIRE_MESSAGE(png_image_finish_read(&image, nullptr, out.rgb.data(), 0, nullptr),
                  image.message);
  return out;
}

}  // namespace lpm::test
