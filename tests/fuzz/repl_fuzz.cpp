// Fuzz target: the repl's command line, one input a line, against a small scene set up once.
// Every line gets a reply ("ok", "error: ...", or the command's output); a crash, a sanitizer
// report, an exception or a hang is a finding. Lines that call step are skipped: step(n) runs n
// steps by design, and a fuzzer's step(1e9) is a long run, not a fault.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "app/repl.hpp"

namespace {

taut::ReplSession& session() {
  static std::unique_ptr<taut::ReplSession> s = [] {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / ("taut-fuzz-repl-" + std::to_string(getpid()));
    fs::create_directories(dir);
    std::ofstream(dir / "scene.lua")
        << "return { dt = 0.01, materials = { c = { kind = 'cloth', strain_limits = {0.95, 1.05} } },\n"
           "  meshes = { { name = 's', material = 'c', grid = { resolution = {3, 3} } } },\n"
           "  pins = { { name = 'p', mesh = 's', vertices = {0, 3} } },\n"
           "  render = { width = 32, height = 24 } }\n";
    std::freopen("/dev/null", "w", stdout);  // the replies
    taut::ReplOptions opt;
    opt.scene = (dir / "scene.lua").string();
    opt.out = (dir / "out").string();
    opt.limits.instructions = 1'000'000;
    opt.limits.memory_bytes = 16u << 20;
    opt.limits.seconds = 1;
    return std::make_unique<taut::ReplSession>(opt);
  }();
  return *s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string line(reinterpret_cast<const char*>(data), size);
  line = line.substr(0, line.find('\n'));
  if (line.find("step") != std::string::npos) return 0;
  // quit() ends a real session; here the session goes on, so a later line still has one
  (void)session().command(line, 1);
  return 0;
}
