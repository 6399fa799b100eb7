#pragma once
// Comparing two RGBA images: how many pixels differ visibly, and a picture of where.
#include "render/image.hpp"

namespace taut {

struct ImageDiff {
  long differing = 0;  // pixels whose largest channel difference exceeds the threshold
  long pixels = 0;
  double fraction = 0;     // differing / pixels
  int max_difference = 0;  // largest channel difference anywhere, 0..255
  Image diff;              // the expected image faded to grey, differing pixels in magenta
};

// threshold: a channel difference up to this (0..255) counts as equal; llvmpipe and GPU drivers
// differ by a level or two along edges. Throws RenderError when the sizes differ.
ImageDiff compare_images(const Image& actual, const Image& expected, int threshold = 8);

}  // namespace taut
