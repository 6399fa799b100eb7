#include "render/image.hpp"

#include <stb_image.h>
#include <stb_image_write.h>

#include <cstdio>
#include <filesystem>

#include "render/headless.hpp"

namespace taut {

void write_png(const std::string& path, const Image& image) {
  std::vector<unsigned char> bytes;
  auto sink = [](void* ctx, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(ctx);
    out->insert(out->end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
  };
  if (!stbi_write_png_to_func(sink, &bytes, image.width, image.height, 4, image.rgba.data(), image.width * 4))
    throw RenderError(path + ": cannot encode PNG");
  const std::string tmp = path + ".part";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw RenderError(tmp + ": cannot open for writing");
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  if (std::fclose(f) != 0 || !ok) {
    std::remove(tmp.c_str());
    throw RenderError(tmp + ": write failed (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw RenderError(path + ": cannot rename into place: " + ec.message());
}

Image read_png(const std::string& path) {
  int w, h, n;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &n, 4);
  if (!data) throw RenderError(path + ": cannot read PNG (" + std::string(stbi_failure_reason()) + ")");
  Image img{w, h, std::vector<std::uint8_t>(data, data + size_t(w) * h * 4)};
  stbi_image_free(data);
  return img;
}

}  // namespace taut
