// The scene sandbox: no way out, and bounded in instructions, time and memory.
#include <catch2/catch.hpp>
#include <chrono>
#include <lua.hpp>

#include "scripting/scene.hpp"

using namespace taut;
using Catch::Matchers::Contains;

namespace {

// Runs `code` in a fresh sandbox; returns "ok: <result as string>" or the error.
std::string run(const std::string& code, const SandboxLimits& limits = {}) {
  LuaSandbox lua(limits);
  std::string err;
  if (!lua.load(code, "t.lua", err)) return "load error: " + err;
  if (!lua.call(0, 1, err)) return err;
  const char* s = luaL_tolstring(lua.L(), -1, nullptr);
  return std::string("ok: ") + (s ? s : "");
}

}  // namespace

TEST_CASE("sandbox: no process, file, module or debug access", "[sandbox]") {
  for (const char* name : {"io", "os", "package", "debug", "require", "dofile", "loadfile", "load", "loadstring",
                           "collectgarbage", "coroutine"}) {
    INFO(name);
    CHECK(run(std::string("return type(") + name + ")") == "ok: nil");
  }
  CHECK(run("return type(string.dump)") == "ok: nil");
  CHECK(run("return type(string.rep)") == "ok: function");
  CHECK(run("return math.floor(2.5)") == "ok: 2");
}

TEST_CASE("sandbox: metatables give no way back to what was removed", "[sandbox]") {
  // the string metatable is the usual route to the string library from any string
  CHECK(run("return getmetatable('')") == "ok: false");
  CHECK(run("return type(('').dump)") == "ok: nil");
  CHECK(run("return type(('').find)") == "ok: nil");
  CHECK_THAT(run("setmetatable('', {})"), Contains("table expected"));
  // _G holds nothing to reach through
  CHECK(run("for k, v in pairs(_G) do if k == 'io' or k == 'os' then return k end end return 'none'") == "ok: none");
}

TEST_CASE("sandbox: binary chunks are refused", "[sandbox]") {
  LuaSandbox lua({});
  std::string err;
  CHECK_FALSE(lua.load(std::string("\x1bLua\x54\x00", 6), "t.lua", err));
  CHECK_THAT(err, Contains("binary"));
}

TEST_CASE("sandbox: a runaway loop ends with a clear error within seconds", "[sandbox]") {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string err = run("while true do end");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK_THAT(err, Contains("t.lua:1:") && Contains("instruction limit exceeded"));
  CHECK(s < 10.0);
  SandboxLimits tiny;
  tiny.instructions = 1'000'000'000'000;
  tiny.seconds = 0.5;
  CHECK_THAT(run("local x = 0 while true do x = x + 1 end", tiny), Contains("time limit exceeded"));
}

TEST_CASE("sandbox: pcall cannot swallow the limits, and still works otherwise", "[sandbox]") {
  SandboxLimits limits;
  limits.instructions = 2'000'000;
  CHECK_THAT(run("while true do pcall(function() while true do end end) end", limits),
             Contains("instruction limit exceeded"));
  CHECK_THAT(run("while true do xpcall(function() while true do end end, function(m) return m end) end", limits),
             Contains("instruction limit exceeded"));
  CHECK(run("local ok, e = pcall(error, 'x') return tostring(ok) .. ' ' .. e") == "ok: false x");
  CHECK(run("local ok, a, b = pcall(function(x) return x, 2 end, 1) return tostring(ok) .. a .. b") == "ok: true12");
  CHECK(run("local ok, m = xpcall(function() error('boom', 0) end, function(m) return 'handled ' .. m end) "
            "return tostring(ok) .. ' ' .. m") == "ok: false handled boom");
  CHECK(run("local ok, v = xpcall(function(a, b) return a + b end, print, 2, 3) return tostring(ok) .. v") == "ok: true5");
}

TEST_CASE("sandbox: an allocation bomb ends with a memory error", "[sandbox]") {
  SandboxLimits limits;
  limits.memory_bytes = 32u << 20;
  CHECK_THAT(run("local t = {} for i = 1, 1e9 do t[i] = string.rep('x', 1000) .. i end", limits),
             Contains("memory limit exceeded (32 MiB"));
  CHECK_THAT(run("return string.rep('x', 1 << 30)", limits), Contains("string.rep: result larger than the memory limit"));
  // several allocations each under the limit, together over it
  CHECK_THAT(run("local a = string.rep('x', 12 << 20) local b = a .. a return #(b .. a)", limits),
             Contains("memory limit exceeded"));
  // the state stays usable after the error
  LuaSandbox lua(limits);
  std::string err;
  REQUIRE(lua.load("local s = string.rep('x', 1 << 30)", "t.lua", err));
  CHECK_FALSE(lua.call(0, 0, err));
  REQUIRE(lua.load("return 1 + 1", "t.lua", err));
  CHECK(lua.call(0, 1, err));
}

TEST_CASE("scene loading applies the sandbox limits", "[sandbox]") {
  SandboxLimits limits;
  limits.instructions = 1'000'000;
  try {
    load_scene_source("local n = 0\nwhile true do n = n + 1 end\nreturn {}", "loop.lua", limits);
    FAIL("no error");
  } catch (const SceneError& e) {
    CHECK_THAT(e.what(), Contains("loop.lua:2:") && Contains("instruction limit exceeded"));
  }
}

TEST_CASE("a scene's load and its pin selectors share one budget", "[sandbox]") {
  SandboxLimits limits;
  limits.instructions = 5'000'000;
  // each call of `where` is cheap (~2e4 instructions) but 33 x 33 = 1089 of them are not
  const std::string scene = R"(return { materials = { c = { kind = "cloth" } },
  meshes = { { name = "s", material = "c", grid = { resolution = {32, 32} } } },
  pins = { { name = "p", mesh = "s", where = function(x, y, z)
    local n = 0 for i = 1, 5000 do n = n + i end return false end } } })";
  CHECK_THROWS_WITH(load_scene_source(scene, "slow.lua", limits), Contains("instruction limit exceeded"));
}

TEST_CASE("scene tables are read raw: metamethods never run in the host", "[sandbox]") {
  // an __index that errors (or loops) would run unprotected if the loader used lua_getfield; read raw,
  // the table has no keys, so the first required one (meshes; materials may be left out) is missing
  const std::string scene = "return setmetatable({}, { __index = function() error('trap') end, "
                            "__len = function() while true do end end })";
  CHECK_THROWS_WITH(load_scene_source(scene, "meta.lua"), Contains("meta.lua:1: meshes: missing"));
}

TEST_CASE("a script that fills its memory still gets a clear error from the loader", "[sandbox]") {
  SandboxLimits limits;
  limits.memory_bytes = 32u << 20;
  // keeps almost all of its memory referenced when it returns
  const std::string scene = R"(local keep = {}
for i = 1, 1e9 do
  local ok = pcall(function() keep[#keep + 1] = string.rep('x', 4096) .. i end)
  if not ok then break end
end
return { keep = keep })";
  CHECK_THROWS_WITH(load_scene_source(scene, "full.lua", limits), Contains("keep: unknown key"));
}

TEST_CASE("sandbox: library loops outside the hook's reach are bounded", "[sandbox]") {
  SandboxLimits limits;
  limits.seconds = 2;
  CHECK(run("return #string.rep('', math.maxinteger)", limits) == "ok: 0");
  CHECK_THAT(run("return string.rep('ab', 1 << 40, ',')", limits), Contains("larger than the memory limit"));
  CHECK(run("return string.rep('ab', 3, ',')", limits) == "ok: ab,ab,ab");
  CHECK(run("return ('x'):rep(2)", limits) == "ok: xx");
  CHECK_THAT(run("table.move({}, 1, math.maxinteger, 1, {})", limits), Contains("range larger than 2^24"));
  CHECK(run("return table.concat(table.move({1, 2, 3}, 1, 3, 2, {}), ',', 2, 4)", limits) == "ok: 1,2,3");
  CHECK_THAT(run("table.insert(setmetatable({}, {__len = function() return math.maxinteger - 1 end}), 1, 0)", limits),
             Contains("__len are not allowed"));
  CHECK(run("local t = {1, 3} table.insert(t, 2, 2) table.remove(t, 1) return t[1] .. t[2]", limits) == "ok: 23");
}

TEST_CASE("sandbox: no finalizers (they would run with the hook off)", "[sandbox]") {
  CHECK_THAT(run("setmetatable({}, {__gc = function() while true do end end})"), Contains("__gc finalizers are not allowed"));
  CHECK(run("return getmetatable(setmetatable({}, {__index = {a = 1}})).__index.a") == "ok: 1");
}

TEST_CASE("sandbox: print survives a bad __tostring", "[sandbox]") {
  CHECK_THAT(run("print('abc', setmetatable({}, {__tostring = function() return {} end}))"),
             Contains("'__tostring' must return a string"));
  CHECK(run("print('a', 1, nil, true) return 'printed'") == "ok: printed");
}
