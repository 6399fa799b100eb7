#pragma once
// `taut run`: simulate a scene, write DIR/report.json, DIR/frames/NNNN.png and (--export)
// DIR/meshes/NNNN.obj or .ply.
#include <functional>
#include <optional>
#include <string>

#include "render/image.hpp"
#include "scripting/sandbox.hpp"

namespace taut {

struct RunOptions {
  std::string scene;
  std::string out;
  std::optional<int> steps;  // overrides the scene's step count
  std::optional<int> every;  // overrides render.every
  bool frames = true;        // false: no images (and no GL context)
  bool quiet = false;
  bool strict = false;             // a step that breaks a guarantee fails the run (exit 1) instead of degrading it
  std::string export_format;       // "obj", "ply", "vtk" or "pc2": OUT/meshes/ at every frame; empty: none
  bool contact_sheet = false;      // OUT/contact_sheet.png: the frames tiled (at most 64, evenly spaced)
  bool overlay_wall_times = true;  // false: the overlay leaves out the stage times (they vary run to run)
  int checkpoint_every = 0;        // > 0: OUT/checkpoints/step_NNNNNNNN.ckpt after every this many steps
  bool resume = false;             // continue from the newest checkpoint in OUT/checkpoints
  SandboxLimits limits;
  // When set, each frame goes here (frame number, image) instead of OUT/frames/NNNN.png; `taut
  // snapshot` compares them. It may throw RenderError, which fails the run like a write error.
  std::function<void(int frame, const Image&)> on_frame;
};

// Exit status: 0 success, every step's guarantees held; 1 failure during the run; 2 bad input;
// 3 the run completed but some step broke a guarantee (the report's verdicts say which); 130 or
// 143 stopped by SIGINT or SIGTERM (the last completed state checkpointed, the report written).
int run_command(const RunOptions& opt);

}  // namespace taut
