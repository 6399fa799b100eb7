#include "scripting/sandbox.hpp"

#include "engine/stop.hpp"

#include <cstdio>
#include <cstdlib>
#include <lua.hpp>
#include <stdexcept>

namespace taut {

namespace {

constexpr int kHookEvery = 1000;  // instructions between budget checks
// Outside calls into the script, the host still pushes keys and reads results; an allocation
// failure there would be an unprotected Lua error (a panic). The script cannot use this headroom.
constexpr std::size_t kHostHeadroom = 16u << 20;

LuaSandbox* self(lua_State* L) {
  void* ud = nullptr;
  lua_getallocf(L, &ud);
  return static_cast<LuaSandbox*>(ud);
}

int scene_print(lua_State* L) {
  // built on the Lua stack: luaL_tolstring may raise (a bad __tostring), and no C++ object may be
  // alive across that longjmp
  const int n = lua_gettop(L);
  lua_pushliteral(L, "[scene]");
  for (int i = 1; i <= n; ++i) {
    lua_pushstring(L, i == 1 ? " " : "\t");
    luaL_tolstring(L, i, nullptr);
  }
  lua_concat(L, 2 * n + 1);
  std::fprintf(stderr, "%s\n", lua_tostring(L, -1));
  return 0;
}

// Library functions whose C loops run outside the instruction hook, wrapped with bounds.
// The original function is upvalue 1.
constexpr lua_Integer kMaxLoop = lua_Integer(1) << 24;

int guarded_rep(lua_State* L) {
  size_t len = 0, sep = 0;
  luaL_checklstring(L, 1, &len);
  const lua_Integer n = luaL_checkinteger(L, 2);
  luaL_optlstring(L, 3, "", &sep);
  if (n <= 0 || (len == 0 && sep == 0)) {
    lua_pushliteral(L, "");  // the original loops n times over nothing
    return 1;
  }
  const double total = double(len) * double(n) + double(sep) * double(n - 1);
  if (total > double(self(L)->limits().memory_bytes))
    return luaL_error(L, "string.rep: result larger than the memory limit");
  lua_pushvalue(L, lua_upvalueindex(1));
  lua_insert(L, 1);
  lua_call(L, lua_gettop(L) - 1, 1);
  return 1;
}

int guarded_move(lua_State* L) {
  const lua_Integer f = luaL_checkinteger(L, 2), e = luaL_checkinteger(L, 3);
  if (e >= f && (e - f >= kMaxLoop || e - f < 0)) return luaL_error(L, "table.move: range larger than 2^24 elements");
  lua_pushvalue(L, lua_upvalueindex(1));
  lua_insert(L, 1);
  lua_call(L, lua_gettop(L) - 1, LUA_MULTRET);
  return lua_gettop(L);
}

// insert and remove shift up to #t elements; a __len metamethod could make #t anything
int guarded_shift(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  if (luaL_getmetafield(L, 1, "__len") != LUA_TNIL)
    return luaL_error(L, "table.insert/remove: tables with __len are not allowed");
  lua_pushvalue(L, lua_upvalueindex(1));
  lua_insert(L, 1);
  lua_call(L, lua_gettop(L) - 1, LUA_MULTRET);
  return lua_gettop(L);
}

// Finalizers run with hooks off (Lua 5.4 GCTM), out of the limits' reach: no __gc for scripts.
int guarded_setmetatable(lua_State* L) {
  if (lua_type(L, 2) == LUA_TTABLE) {
    lua_pushliteral(L, "__gc");
    if (lua_rawget(L, 2) != LUA_TNIL) return luaL_error(L, "setmetatable: __gc finalizers are not allowed in scenes");
    lua_pop(L, 1);
  }
  lua_pushvalue(L, lua_upvalueindex(1));
  lua_insert(L, 1);
  lua_call(L, lua_gettop(L) - 1, 1);
  return 1;
}

void wrap(lua_State* L, int table, const char* name, lua_CFunction guard) {
  table = lua_absindex(L, table);
  lua_getfield(L, table, name);
  lua_pushcclosure(L, guard, 1);
  lua_setfield(L, table, name);
}

}  // namespace

void* LuaSandbox::alloc(void* ud, void* ptr, std::size_t osize, std::size_t nsize) {
  auto* s = static_cast<LuaSandbox*>(ud);
  const std::size_t old = ptr ? osize : 0;
  if (nsize == 0) {
    std::free(ptr);
    s->used_ -= old;
    return nullptr;
  }
  const std::size_t limit = s->limits_.memory_bytes + (s->in_call_ ? 0 : kHostHeadroom);
  if (nsize > old && s->used_ - old + nsize > limit) {
    return nullptr;  // Lua raises a memory error
  }
  void* p = std::realloc(ptr, nsize);
  if (p) s->used_ = s->used_ - old + nsize;
  return p;
}

// Raises `msg` located at the Lua function running when the hook fired (level 0 inside a hook;
// luaL_error's level 1 would name the caller).
[[noreturn]] static void raise_here(lua_State* L, const char* msg) {
  lua_Debug ar;
  if (lua_getstack(L, 0, &ar) && lua_getinfo(L, "Sl", &ar) && ar.currentline > 0)
    lua_pushfstring(L, "%s:%d: %s", ar.short_src, ar.currentline, msg);
  else
    lua_pushstring(L, msg);
  lua_error(L);
  std::abort();  // lua_error does not return
}

void LuaSandbox::hook(lua_State* L, lua_Debug*) {
  LuaSandbox* s = self(L);
  s->executed_ += kHookEvery;
  char msg[96];  // lua_pushfstring knows neither %lld nor %.1f
  if (s->executed_ > s->limits_.instructions) {
    std::snprintf(msg, sizeof msg, "instruction limit exceeded (%lld instructions; a runaway loop?)",
                  s->limits_.instructions);
    raise_here(L, msg);
  }
  // SIGINT or SIGTERM in `taut run` (engine/stop.hpp): a long on_step gives way too
  if (stop_requested()) raise_here(L, "stopped by a signal");
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - s->started_).count();
  if (elapsed > s->limits_.seconds) {
    std::snprintf(msg, sizeof msg, "time limit exceeded (%.1f s per call into the script)", s->limits_.seconds);
    raise_here(L, msg);
  }
}

bool LuaSandbox::budget_exhausted() const {
  return executed_ > limits_.instructions || stop_requested() ||
         std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count() > limits_.seconds;
}

// Lua's own pcall would let `while true do pcall(spin) end` catch the limit error forever.
int LuaSandbox::pcall(lua_State* L) {
  luaL_checkany(L, 1);
  const int status = lua_pcall(L, lua_gettop(L) - 1, LUA_MULTRET, 0);
  if (status != LUA_OK && self(L)->budget_exhausted()) return lua_error(L);
  luaL_checkstack(L, 1, "pcall results");
  lua_pushboolean(L, status == LUA_OK);
  lua_insert(L, 1);
  return lua_gettop(L);
}

int LuaSandbox::xpcall(lua_State* L) {
  const int n = lua_gettop(L);
  luaL_checktype(L, 2, LUA_TFUNCTION);
  lua_pushvalue(L, 1);  // f, handler, args..., f
  lua_rotate(L, 3, 1);  // f, handler, f, args...
  const int status = lua_pcall(L, n - 2, LUA_MULTRET, 2);
  if (status != LUA_OK && self(L)->budget_exhausted()) return lua_error(L);
  luaL_checkstack(L, 1, "xpcall results");
  lua_pushboolean(L, status == LUA_OK);
  lua_replace(L, 1);  // status, handler, results...
  lua_remove(L, 2);
  return lua_gettop(L);
}

LuaSandbox::LuaSandbox(const SandboxLimits& limits) : limits_(limits) {
  L_ = lua_newstate(&LuaSandbox::alloc, this);
  if (!L_) throw std::runtime_error("cannot create a Lua state");
  lua_sethook(L_, &LuaSandbox::hook, LUA_MASKCOUNT, kHookEvery);
  open_libraries();
}

LuaSandbox::~LuaSandbox() {
  if (L_) lua_close(L_);
}

void LuaSandbox::open_libraries() {
  lua_State* L = L_;
  static const luaL_Reg libs[] = {{LUA_GNAME, luaopen_base},
                                  {LUA_TABLIBNAME, luaopen_table},
                                  {LUA_STRLIBNAME, luaopen_string},
                                  {LUA_MATHLIBNAME, luaopen_math},
                                  {LUA_UTF8LIBNAME, luaopen_utf8}};
  for (const auto& lib : libs) {
    luaL_requiref(L, lib.name, lib.func, 1);
    lua_pop(L, 1);
  }
  // chunk and file loading, the collector's controls: gone
  for (const char* name : {"dofile", "loadfile", "load", "loadstring", "require", "collectgarbage"}) {
    lua_pushnil(L);
    lua_setglobal(L, name);
  }
  lua_pushcfunction(L, scene_print);
  lua_setglobal(L, "print");
  lua_pushglobaltable(L);
  wrap(L, -1, "setmetatable", guarded_setmetatable);
  lua_pop(L, 1);
  lua_getglobal(L, "table");
  wrap(L, -1, "move", guarded_move);
  wrap(L, -1, "insert", guarded_shift);
  wrap(L, -1, "remove", guarded_shift);
  lua_pop(L, 1);
  lua_pushcfunction(L, &LuaSandbox::pcall);
  lua_setglobal(L, "pcall");
  lua_pushcfunction(L, &LuaSandbox::xpcall);
  lua_setglobal(L, "xpcall");
  // string.dump exposes bytecode; pattern matching can run unbounded inside C, out of the hook's reach
  lua_getglobal(L, "string");
  for (const char* name : {"dump", "find", "match", "gmatch", "gsub"}) {
    lua_pushnil(L);
    lua_setfield(L, -2, name);
  }
  wrap(L, -1, "rep", guarded_rep);
  lua_pop(L, 1);
  // the string metatable (shared by all strings) is read-only to scripts
  lua_pushliteral(L, "");
  if (lua_getmetatable(L, -1)) {
    lua_pushboolean(L, 0);
    lua_setfield(L, -2, "__metatable");
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
}

bool LuaSandbox::load(const std::string& source, const std::string& chunkname, std::string& error) {
  in_call_ = true;  // compiling is the script's allocation
  const int rc = luaL_loadbufferx(L_, source.data(), source.size(), ("@" + chunkname).c_str(), "t");
  in_call_ = false;
  if (rc == LUA_OK) return true;
  error = lua_tostring(L_, -1) ? lua_tostring(L_, -1) : "cannot load chunk";
  if (rc == LUA_ERRMEM) error = chunkname + ": memory limit exceeded while loading";
  lua_pop(L_, 1);
  return false;
}

bool LuaSandbox::call(int nargs, int nresults, std::string& error, bool fresh_budget) {
  if (fresh_budget) {
    executed_ = 0;
    started_ = std::chrono::steady_clock::now();
  }
  in_call_ = true;
  const int rc = lua_pcall(L_, nargs, nresults, 0);
  in_call_ = false;
  if (rc == LUA_OK) return true;
  if (rc == LUA_ERRMEM) {
    error = "memory limit exceeded (" + std::to_string(limits_.memory_bytes >> 20) + " MiB; an allocation bomb?)";
  } else {
    error = lua_tostring(L_, -1) ? lua_tostring(L_, -1) : "error object is not a string";
  }
  lua_pop(L_, 1);
  return false;
}

}  // namespace taut
