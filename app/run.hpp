#pragma once
// `taut run`: simulate a scene, write DIR/report.json and DIR/frames/NNNN.png.
#include <optional>
#include <string>

#include "scripting/sandbox.hpp"

namespace taut {

struct RunOptions {
  std::string scene;
  std::string out;
  std::optional<int> steps;   // overrides the scene's step count
  std::optional<int> every;   // overrides render.every
  bool frames = true;         // false: no images (and no GL context)
  bool quiet = false;
  SandboxLimits limits;
};

// Exit status: 0 success, 1 failure during the run, 2 bad input.
int run_command(const RunOptions& opt);

}  // namespace taut
