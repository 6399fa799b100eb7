#include "scripting/sandbox.hpp"

#include <cstdio>
#include <cstdlib>
#include <lua.hpp>
#include <stdexcept>

namespace taut {

namespace {

constexpr int kHookEvery = 1000;  // instructions between budget checks

LuaSandbox* self(lua_State* L) {
  void* ud = nullptr;
  lua_getallocf(L, &ud);
  return static_cast<LuaSandbox*>(ud);
}

int scene_print(lua_State* L) {
  const int n = lua_gettop(L);
  std::string line;
  for (int i = 1; i <= n; ++i) {
    if (i > 1) line += '\t';
    line += luaL_tolstring(L, i, nullptr);
    lua_pop(L, 1);
  }
  std::fprintf(stderr, "[scene] %s\n", line.c_str());
  return 0;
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
  if (nsize > old && s->used_ - old + nsize > s->limits_.memory_bytes) {
    s->memory_exceeded_ = true;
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
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - s->started_).count();
  if (elapsed > s->limits_.seconds) {
    std::snprintf(msg, sizeof msg, "time limit exceeded (%.1f s per call into the script)", s->limits_.seconds);
    raise_here(L, msg);
  }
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
  static const luaL_Reg libs[] = {{LUA_GNAME, luaopen_base},        {LUA_TABLIBNAME, luaopen_table},
                                  {LUA_STRLIBNAME, luaopen_string}, {LUA_MATHLIBNAME, luaopen_math},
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
  // string.dump exposes bytecode; pattern matching can run unbounded inside C, out of the hook's reach
  lua_getglobal(L, "string");
  for (const char* name : {"dump", "find", "match", "gmatch", "gsub"}) {
    lua_pushnil(L);
    lua_setfield(L, -2, name);
  }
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
  memory_exceeded_ = false;
  const int rc = luaL_loadbufferx(L_, source.data(), source.size(), ("@" + chunkname).c_str(), "t");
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
  memory_exceeded_ = false;
  const int rc = lua_pcall(L_, nargs, nresults, 0);
  if (rc == LUA_OK) return true;
  if (rc == LUA_ERRMEM || memory_exceeded_) {
    error = "memory limit exceeded (" + std::to_string(limits_.memory_bytes >> 20) + " MiB; an allocation bomb?)";
    // keep the script's own location when Lua gave one
    if (rc != LUA_ERRMEM && lua_tostring(L_, -1)) error = std::string(lua_tostring(L_, -1)) + " [" + error + "]";
  } else {
    error = lua_tostring(L_, -1) ? lua_tostring(L_, -1) : "error object is not a string";
  }
  lua_pop(L_, 1);
  return false;
}

}  // namespace taut
