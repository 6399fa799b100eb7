#pragma once
// `taut repl`: a scene driven by commands on stdin, one Lua chunk a line (docs/repl.md).
#include <string>

#include "scripting/sandbox.hpp"

namespace taut {

struct ReplOptions {
  std::string scene;
  std::string out;       // where snapshot(name) writes
  SandboxLimits limits;  // for the scene and for every command
};

// Exit status: 0 after quit() or the end of input, 2 bad input (scene, --out).
int repl_command(const ReplOptions& opt);

}  // namespace taut
