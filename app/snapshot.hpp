#pragma once
// `taut snapshot`: render a scene's frames as `taut run` does and compare them with stored
// reference PNGs (docs/snapshots.md).
#include <string>

#include "app/run.hpp"

namespace taut {

struct SnapshotOptions {
  RunOptions run;            // scene, steps, every, limits; run.out is OUT (empty: a temp directory)
  std::string ref;           // directory of the references NNNN.png
  bool update = false;       // write the references instead of comparing
  double tolerance = 0.005;  // fraction of a frame's pixels allowed to differ
  int threshold = 8;         // a channel difference up to this (of 255) counts as equal
};

// Exit status: 0 every frame matches (or the references were written), 1 a mismatch, a missing
// or extra reference, or a failed run; 2 bad input.
int snapshot_command(SnapshotOptions opt);

}  // namespace taut
