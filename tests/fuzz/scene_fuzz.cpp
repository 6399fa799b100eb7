// Fuzz target: the scene loader on arbitrary Lua text (sandbox, key checks, model building).
// Every input must end in a scene or a SceneError, within the sandbox's limits; anything else
// (a crash, a sanitizer report, another exception, a hang) is a finding.
#include <cstdint>
#include <string>

#include "scripting/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  taut::SandboxLimits limits;
  limits.instructions = 2'000'000;
  limits.memory_bytes = 32u << 20;
  limits.seconds = 2;
  try {
    (void)taut::load_scene_source(std::string(reinterpret_cast<const char*>(data), size), "fuzz.lua", limits);
  } catch (const taut::SceneError&) {
  }
  return 0;
}
