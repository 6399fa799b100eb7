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

// The image shrunk by an integer factor (box filter over factor x factor pixels).
Image downscale(const Image& img, int factor);

// Frames tiled row by row into one image, `columns` wide, on a dark background with a 4-pixel gap.
// All images must have the size of the first.
Image tile_images(const std::vector<Image>& images, int columns);

// `text` drawn into the image with its top left at (x, y) pixels, in stb_easy_font's segment
// font (about 7 pixels tall) magnified `scale` times, white on a dark box: labels that survive a
// downscaled frame (contact sheet tiles).
void draw_label(Image& img, int x, int y, const std::string& text, int scale = 2);

// Writes through a temporary file renamed into place, so a reader never sees half a PNG.
// Throws RenderError naming the path.
void write_png(const std::string& path, const Image& image);
// Throws RenderError naming the path.
Image read_png(const std::string& path);

}  // namespace taut
