#pragma once
// RGBA8 images and PNG files.
#include <cstdint>
#include <string>
#include <vector>

namespace taut {

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  // rows from the top
};

// Writes through a temporary file renamed into place, so a reader never sees half a PNG.
// Throws RenderError naming the path.
void write_png(const std::string& path, const Image& image);
// Throws RenderError naming the path.
Image read_png(const std::string& path);

}  // namespace taut
