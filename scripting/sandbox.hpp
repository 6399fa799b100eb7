#pragma once
// A Lua 5.4 state for untrusted scene scripts: only the base (minus file and chunk loading),
// table, string (minus dump and pattern matching), math and utf8 libraries; text chunks only;
// a bound on executed instructions, on wall time and on allocated memory. Anything beyond the
// bounds raises an ordinary Lua error, so a runaway script ends with a message instead of a hang.
#include <chrono>
#include <cstddef>
#include <string>

struct lua_State;
struct lua_Debug;

namespace taut {

struct SandboxLimits {
  long long instructions = 200'000'000;   // per call into the script (the load, or one on_step)
  std::size_t memory_bytes = 256u << 20;  // for the whole state
  double seconds = 10.0;                  // wall time per call into the script (likewise)
};

class LuaSandbox {
 public:
  explicit LuaSandbox(const SandboxLimits& limits);
  ~LuaSandbox();
  LuaSandbox(const LuaSandbox&) = delete;
  LuaSandbox& operator=(const LuaSandbox&) = delete;

  lua_State* L() const { return L_; }
  const SandboxLimits& limits() const { return limits_; }
  std::size_t memory_in_use() const { return used_; }

  // Compiles `source` as a text chunk named `@chunkname` and pushes it; returns false and sets
  // `error` (file:line: message) on a syntax error.
  bool load(const std::string& source, const std::string& chunkname, std::string& error);
  // lua_pcall; on failure sets `error` and pops it. `fresh_budget`: restart the instruction and
  // time budgets (false: the call continues the previous one's, as a scene's load and its `where`
  // functions share one budget).
  bool call(int nargs, int nresults, std::string& error, bool fresh_budget = true);

 private:
  static void* alloc(void* ud, void* ptr, std::size_t osize, std::size_t nsize);
  static void hook(lua_State* L, ::lua_Debug* ar);
  // pcall and xpcall that cannot swallow the instruction and time limits
  static int pcall(lua_State* L);
  static int xpcall(lua_State* L);
  bool budget_exhausted() const;
  void open_libraries();

  SandboxLimits limits_;
  lua_State* L_ = nullptr;
  std::size_t used_ = 0;
  bool in_call_ = false;  // the script runs: its memory limit applies without the host's headroom
  long long executed_ = 0;
  std::chrono::steady_clock::time_point started_;
};

}  // namespace taut
