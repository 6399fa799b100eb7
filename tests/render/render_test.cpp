// Headless rendering through EGL: a frame of the right size that is not blank.
#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>

#include "render/compare.hpp"
#include "render/renderer.hpp"

using namespace taut;

namespace {

DrawMesh square(float strain) {
  DrawMesh m;
  m.xyz = {-0.5f, 0, -0.5f, 0.5f, 0, -0.5f, 0.5f, 0, 0.5f, -0.5f, 0, 0.5f};
  m.tris = {0, 1, 2, 0, 2, 3};
  m.strain = {strain, strain};
  return m;
}

// fraction of pixels that differ from the top-left pixel (the background)
double coverage(const Image& img) {
  size_t differ = 0;
  for (size_t p = 0; p < size_t(img.width) * img.height; ++p)
    for (int c = 0; c < 3; ++c)
      if (std::abs(int(img.rgba[4 * p + c]) - int(img.rgba[c])) > 8) {
        ++differ;
        break;
      }
  return double(differ) / (double(img.width) * img.height);
}

}  // namespace

TEST_CASE("heatmap colours: white at rest, blue compressed, red stretched", "[render]") {
  const auto rest = heatmap_colour(1.0f, 0.9f, 1.1f);
  CHECK(rest[0] > 0.9f);
  CHECK(rest[2] > 0.9f);
  const auto lo = heatmap_colour(0.9f, 0.9f, 1.1f), below = heatmap_colour(0.5f, 0.9f, 1.1f);
  CHECK(lo[2] > lo[0] + 0.5f);
  CHECK(below == lo);  // saturates beyond the range
  const auto hi = heatmap_colour(1.1f, 0.9f, 1.1f);
  CHECK(hi[0] > hi[2] + 0.5f);
}

TEST_CASE("headless frame: right size, not blank, PNG round trip", "[render]") {
  std::unique_ptr<HeadlessContext> ctx;
  try {
    ctx = HeadlessContext::create();
  } catch (const RenderError& e) {
    FAIL("no headless GL context: " << e.what());
  }
  INFO(ctx->description());
  Renderer r;
  FrameSpec spec;
  spec.width = 320;
  spec.height = 200;
  spec.camera.eye = {0, 1.5f, 1.5f};
  spec.camera.target = {0, 0, 0};
  spec.ground = false;

  const Image empty = r.render({}, spec, nullptr);
  CHECK(empty.width == 320);
  CHECK(empty.height == 200);
  CHECK(coverage(empty) == 0.0);

  const Image img = r.render({square(1.1f)}, spec, nullptr);
  const double covered = coverage(img);
  CHECK(covered > 0.1);
  CHECK(covered < 0.9);
  // the square is stretched: its centre pixel is red
  const size_t centre = 4 * (size_t(spec.height / 2) * spec.width + spec.width / 2);
  CHECK(int(img.rgba[centre]) > int(img.rgba[centre + 2]) + 60);

  Overlay o;
  o.title = "test";
  o.rows = {{"frame", "0"}};
  const Image with_overlay = r.render({square(1.0f)}, spec, &o);
  CHECK(coverage(with_overlay) > coverage(r.render({square(1.0f)}, spec, nullptr)));

  const std::string path = (std::filesystem::temp_directory_path() / "taut_render_test.png").string();
  write_png(path, img);
  const Image back = read_png(path);
  CHECK(back.width == img.width);
  CHECK(back.height == img.height);
  CHECK(back.rgba == img.rgba);
  std::filesystem::remove(path);
}

TEST_CASE("PNG writing to a missing directory fails with the path", "[render]") {
  Image img{2, 2, std::vector<std::uint8_t>(16, 255)};
  CHECK_THROWS_WITH(write_png("/nonexistent/dir/x.png", img), Catch::Matchers::Contains("/nonexistent/dir/x.png"));
}

TEST_CASE("image comparison: fraction of pixels beyond the threshold, diff image, sizes", "[render]") {
  const Image a{4, 5, std::vector<std::uint8_t>(4 * 4 * 5, 100)};
  Image b = a;
  const ImageDiff same = compare_images(a, b, 8);
  CHECK(same.differing == 0);
  CHECK(same.fraction == 0.0);
  CHECK(same.diff.width == 4);
  CHECK(same.diff.height == 5);

  b.rgba[4 * 3 + 1] = 108;  // pixel 3, green: exactly at the threshold counts as equal
  CHECK(compare_images(a, b, 8).differing == 0);
  b.rgba[4 * 7 + 3] = 91;  // pixel 7, alpha: one level beyond
  const ImageDiff one = compare_images(a, b, 8);
  CHECK(one.differing == 1);
  CHECK(one.fraction == Approx(1.0 / 20));
  CHECK(one.max_difference == 9);
  // the differing pixel stands out in magenta, the others are grey
  CHECK(int(one.diff.rgba[4 * 7]) > 128);
  CHECK(int(one.diff.rgba[4 * 7 + 1]) == 0);
  CHECK(one.diff.rgba[4 * 3] == one.diff.rgba[4 * 3 + 1]);
  CHECK(compare_images(a, b, 9).differing == 0);

  const Image c{5, 4, a.rgba};
  CHECK_THROWS_WITH(compare_images(a, c, 8), Catch::Matchers::Contains("4x5") && Catch::Matchers::Contains("5x4"));
}

TEST_CASE("a label is drawn white on a dark box at its place, and nothing else changes", "[render]") {
  Image img;
  img.width = 120;
  img.height = 40;
  img.rgba.assign(size_t(img.width * img.height * 4), 128);
  draw_label(img, 10, 5, "step 40", 2);
  int white = 0, dark = 0, grey_outside = 0, changed_outside = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const std::uint8_t* p = &img.rgba[4 * (size_t(y) * img.width + x)];
      const bool inside = x >= 10 && y >= 5;  // the label grows right and down from (10, 5)
      if (p[0] == 240) ++white;
      if (p[0] == 20) ++dark;
      if (!inside) (p[0] == 128 ? grey_outside : changed_outside)++;
    }
  CHECK(white > 40);    // the glyphs' segments, magnified
  CHECK(dark > white);  // the box around them
  CHECK(changed_outside == 0);
  CHECK(grey_outside > 0);
  // clipped at the image's edge, not written past it
  Image tiny;
  tiny.width = 8;
  tiny.height = 8;
  tiny.rgba.assign(8 * 8 * 4, 0);
  draw_label(tiny, 4, 4, "step 123456", 3);
  CHECK(tiny.rgba.size() == 8 * 8 * 4);
}
