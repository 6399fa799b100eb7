#pragma once
// `taut repl`: a scene driven by commands on stdin, one Lua chunk a line (docs/repl.md).
#include <memory>
#include <string>

#include "scripting/sandbox.hpp"

namespace taut {

struct ReplOptions {
  std::string scene;
  std::string out;       // where snapshot(name) writes
  SandboxLimits limits;  // for the scene and for every command
};

struct ReplSessionState;

// A scene and its commands, one line at a time (the repl's loop; the fuzz target's entry).
class ReplSession {
 public:
  // Throws (the scene's SceneError, --out's std::runtime_error).
  explicit ReplSession(const ReplOptions& opt);
  ~ReplSession();
  ReplSession(const ReplSession&) = delete;
  ReplSession& operator=(const ReplSession&) = delete;
  // Runs `line`, the n-th of the input, and prints its one reply line on stdout; false once
  // quit() ran.
  bool command(std::string line, int n);

 private:
  std::unique_ptr<ReplSessionState> s_;
};

// Exit status: 0 after quit() or the end of input, 2 bad input (scene, --out).
int repl_command(const ReplOptions& opt);

}  // namespace taut
