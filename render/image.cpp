#include "render/image.hpp"

#include <cerrno>
#include <cstring>

#include <stb_easy_font.h>
#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "render/headless.hpp"

namespace taut {

void draw_label(Image& img, int x, int y, const std::string& text, int scale) {
  std::string t = text;  // stb_easy_font takes a mutable string
  // quads of 4 vertices of 16 bytes (x, y, z, colour); 64 quads per character is ample
  std::vector<char> buf(std::max<size_t>(1, t.size()) * 64 * 4 * 16);
  unsigned char white[4] = {255, 255, 255, 255};
  const int quads = stb_easy_font_print(0, 0, t.data(), white, buf.data(), int(buf.size()));
  auto fill = [&](int x0, int y0, int x1, int y1, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    x0 = std::max(x0, 0), y0 = std::max(y0, 0), x1 = std::min(x1, img.width), y1 = std::min(y1, img.height);
    for (int py = y0; py < y1; ++py)
      for (int px = x0; px < x1; ++px) {
        std::uint8_t* p = &img.rgba[4 * (size_t(py) * size_t(img.width) + size_t(px))];
        p[0] = r, p[1] = g, p[2] = b, p[3] = 255;
      }
  };
  const int pad = scale * 2;
  fill(x, y, x + scale * stb_easy_font_width(t.data()) + 2 * pad, y + scale * stb_easy_font_height(t.data()) + 2 * pad,
       20, 22, 26);
  for (int q = 0; q < quads; ++q) {
    float v[4][4];
    std::memcpy(v, buf.data() + size_t(q) * 64, sizeof v);
    float lx = v[0][0], ly = v[0][1], hx = v[0][0], hy = v[0][1];
    for (int k = 1; k < 4; ++k)
      lx = std::min(lx, v[k][0]), ly = std::min(ly, v[k][1]), hx = std::max(hx, v[k][0]), hy = std::max(hy, v[k][1]);
    fill(x + pad + int(lx * scale), y + pad + int(ly * scale), x + pad + int(hx * scale), y + pad + int(hy * scale),
         240, 240, 240);
  }
}

void write_png(const std::string& path, const Image& image) {
  std::vector<unsigned char> bytes;
  auto sink = [](void* ctx, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(ctx);
    out->insert(out->end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
  };
  if (!stbi_write_png_to_func(sink, &bytes, image.width, image.height, 4, image.rgba.data(), image.width * 4))
    throw RenderError(path + ": cannot encode PNG");
  // PATH.part renamed into place: a frame is whole or absent
  const std::string tmp = path + ".part";
  auto fail = [&](int err) {
    std::remove(tmp.c_str());
    throw RenderError(path + ": cannot write: " + std::strerror(err));
  };
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) fail(errno);
  int err = 0;
  if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fflush(f) != 0) err = errno ? errno : EIO;
  if (std::fclose(f) != 0 && !err) err = errno;
  if (err) fail(err);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail(errno);
}

Image read_png(const std::string& path) {
  int w, h, n;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &n, 4);
  if (!data) throw RenderError(path + ": cannot read PNG (" + std::string(stbi_failure_reason()) + ")");
  Image img{w, h, std::vector<std::uint8_t>(data, data + size_t(w) * h * 4)};
  stbi_image_free(data);
  return img;
}

Image downscale(const Image& img, int factor) {
  if (factor <= 1) return img;
  Image out{img.width / factor, img.height / factor, {}};
  out.rgba.assign(size_t(out.width) * out.height * 4, 0);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < 4; ++c) {
        int sum = 0;
        for (int dy = 0; dy < factor; ++dy)
          for (int dx = 0; dx < factor; ++dx)
            sum += img.rgba[(size_t(y * factor + dy) * img.width + (x * factor + dx)) * 4 + c];
        out.rgba[(size_t(y) * out.width + x) * 4 + c] = std::uint8_t((sum + factor * factor / 2) / (factor * factor));
      }
  return out;
}

Image tile_images(const std::vector<Image>& images, int columns) {
  if (images.empty() || columns < 1) return {};
  const int w = images[0].width, h = images[0].height, gap = 4;
  const int rows = (int(images.size()) + columns - 1) / columns;
  Image out{columns * w + (columns + 1) * gap, rows * h + (rows + 1) * gap, {}};
  out.rgba.assign(size_t(out.width) * out.height * 4, 0);
  for (size_t p = 0; p < out.rgba.size(); p += 4) {
    out.rgba[p] = out.rgba[p + 1] = out.rgba[p + 2] = 24;
    out.rgba[p + 3] = 255;
  }
  for (size_t k = 0; k < images.size(); ++k) {
    const Image& im = images[k];
    if (im.width != w || im.height != h) throw RenderError("tile_images: images of different sizes");
    const int x0 = gap + int(k % columns) * (w + gap), y0 = gap + int(k / columns) * (h + gap);
    for (int y = 0; y < h; ++y)
      std::copy_n(im.rgba.begin() + size_t(y) * w * 4, size_t(w) * 4,
                  out.rgba.begin() + (size_t(y0 + y) * out.width + x0) * 4);
  }
  return out;
}

}  // namespace taut
