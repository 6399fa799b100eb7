#include "render/compare.hpp"

#include <algorithm>
#include <cstdlib>
#include <string>

#include "render/headless.hpp"

namespace taut {

ImageDiff compare_images(const Image& actual, const Image& expected, int threshold) {
  if (actual.width != expected.width || actual.height != expected.height)
    throw RenderError("image sizes differ: " + std::to_string(actual.width) + "x" + std::to_string(actual.height) +
                      " against the expected " + std::to_string(expected.width) + "x" +
                      std::to_string(expected.height));
  ImageDiff d;
  d.pixels = long(actual.width) * actual.height;
  d.diff = {actual.width, actual.height, std::vector<std::uint8_t>(size_t(d.pixels) * 4)};
  for (long p = 0; p < d.pixels; ++p) {
    const std::uint8_t* a = &actual.rgba[4 * p];
    const std::uint8_t* e = &expected.rgba[4 * p];
    int largest = 0;
    for (int c = 0; c < 4; ++c) largest = std::max(largest, std::abs(int(a[c]) - int(e[c])));
    d.max_difference = std::max(d.max_difference, largest);
    std::uint8_t* out = &d.diff.rgba[4 * p];
    if (largest > threshold) {
      ++d.differing;
      // brighter for larger differences, never so dark that a small one is missed
      const auto v = std::uint8_t(std::min(255, 128 + largest));
      out[0] = v, out[1] = 0, out[2] = v;
    } else {
      // faded grey keeps the picture recognisable without competing with the magenta
      const auto grey = std::uint8_t(160 + (int(e[0]) + int(e[1]) + int(e[2])) / 12);
      out[0] = out[1] = out[2] = grey;
    }
    out[3] = 255;
  }
  d.fraction = d.pixels ? double(d.differing) / double(d.pixels) : 0.0;
  return d;
}

}  // namespace taut
