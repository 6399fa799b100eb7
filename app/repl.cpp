#include "app/repl.hpp"

#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <lua.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string_view>
#include <utility>

#include "app/frame.hpp"
#include "app/report.hpp"
#include "app/simulation.hpp"
#include "engine/registry.hpp"
#include "engine/step/step.hpp"
#include "render/headless.hpp"
#include "render/renderer.hpp"
#include "scripting/scene.hpp"

namespace fs = std::filesystem;

namespace taut {

// What a repl session holds between its commands.
struct ReplSessionState {
  ReplOptions opt;
  std::unique_ptr<Simulation> sim;
  OverlayStats ov;
  bool paused = false;
  OverlayPanel panel;
  std::unique_ptr<HeadlessContext> gl;  // made by the first snapshot or click
  std::unique_ptr<Renderer> renderer;
  int frames = 0;
  bool printed = false;  // the current command wrote its own line
  bool quit = false;
  Scene& scene() { return sim->scene(); }
};

namespace {

using Session = ReplSessionState;

// The solver of the first strain-limited material (every material gets the same one from set()).
std::string current_solver(const Scene& sc) {
  for (const auto& m : sc.sim.materials)
    if (m.strain_limits) return m.limiting.solver;
  return sc.sim.materials.empty() ? "ipm" : sc.sim.materials.front().limiting.solver;
}

// Rebuilds model and stepper from `def` (a changed copy of the scene's), keeping the state: the
// stepper sets up its projection solvers from the model once, at construction.
void rebuild_or_explain(Session& s, const SimDef& def, const std::string& key) {
  try {
    s.sim->rebuild(def);
  } catch (const DefinitionError& e) {
    throw std::runtime_error("set: " + key + ": " + e.what());
  }
  measure_state(s.sim->model(), s.sim->state(), s.ov.strain);
}

void set_solver(Session& s, const std::string& solver) {
  SimDef def = s.scene().sim;
  for (auto& m : def.materials) m.limiting.solver = solver;
  rebuild_or_explain(s, def, "solver");
}

void step_once(Session& s) {
  const State before = s.sim->state();  // a failed step leaves the state as it was
  try {
    const StepReport r = s.sim->advance();
    s.ov.strain = r.strain;
    s.ov.newton_iterations = r.newton.iterations;
    s.ov.limiting = r.limiting;
    s.ov.limiting_status = limiting_status(r);
    s.ov.held = r.verdict.held();
    s.ov.collisions = r.collisions;
    s.ov.wall = r.wall;
  } catch (...) {
    s.sim->state() = before;
    throw;
  }
}

// What a click on the panel changed, applied as set() would.
void apply_panel(Session& s) {
  Scene& sc = s.scene();
  s.paused = s.panel.paused;
  sc.render.wireframe = s.panel.wireframe;
  sc.render.ground = s.panel.ground;
  const std::string& solver = s.panel.solvers.at(s.panel.solver);
  if (solver != current_solver(sc)) set_solver(s, solver);
  for (int presses = std::exchange(s.panel.step_presses, 0); presses > 0; --presses) step_once(s);
}

Image render(Session& s) {
  if (!s.renderer) {
    auto gl = HeadlessContext::create();
    auto renderer = std::make_unique<Renderer>();
    s.gl = std::move(gl);
    s.renderer = std::move(renderer);
  }
  Scene& sc = s.scene();
  s.panel.paused = s.paused;
  s.panel.wireframe = sc.render.wireframe;
  s.panel.ground = sc.render.ground;
  s.panel.solver = 0;
  for (size_t i = 0; i < s.panel.solvers.size(); ++i)
    if (s.panel.solvers[i] == current_solver(sc)) s.panel.solver = int(i);
  const State& state = s.sim->state();
  s.ov.frame = s.frames;
  s.ov.step = state.step;
  s.ov.t = state.t;
  Overlay overlay = make_overlay(sc, s.ov);
  overlay.panel = &s.panel;
  // every frame: set() may have changed the wireframe, the ground or the heatmap's limits
  FrameSpec spec = frame_spec(sc, s.sim->model());
  const std::vector<DrawMesh> meshes =
      draw_meshes(s.sim->model(), state, sc.render.scalar, s.ov.collisions.contact_vertices);
  fit_scalar_range(spec, sc.render, meshes);
  Image img = s.renderer->render(meshes, spec, sc.render.overlay ? &overlay : nullptr);
  ++s.frames;
  apply_panel(s);
  return img;
}

void click(Session& s, const std::string& label) {
  if (!s.scene().render.overlay) throw std::runtime_error("click: the overlay is off; set(\"overlay\", true) first");
  if (!s.renderer || s.renderer->control_rects().empty()) render(s);  // lays the panel out
  std::string known;
  for (const ControlRect& r : s.renderer->control_rects()) {
    if (r.label == label) {
      s.renderer->queue_click(0.5f * (r.x0 + r.x1), 0.5f * (r.y0 + r.y1));
      render(s);  // the frame that processes the press; its image is not kept
      return;
    }
    known += (known.empty() ? "" : ", ") + r.label;
  }
  throw std::runtime_error("click: no control '" + label + "'; the controls are: " + known);
}

void print_stats(Session& s) {
  const StrainStats& st = s.ov.strain;
  const State& state = s.sim->state();
  nlohmann::json j = {{"step", state.step},
                      {"t", state.t},
                      {"max_sigma", st.max_sigma},
                      {"min_sigma", st.min_sigma},
                      {"max_violation", st.max_violation ? nlohmann::json(*st.max_violation) : nlohmann::json(nullptr)},
                      {"flipped", st.flipped},
                      {"newton_iterations", s.ov.newton_iterations},
                      {"paused", s.paused},
                      {"held", s.ov.held}};
  const LimitReport& l = s.ov.limiting;
  if (state.step > 0 && l.active)
    j["strain_limiting"] = {{"solver", l.solver},
                            {"mode", l.mode},
                            {"status", s.ov.limiting_status},
                            {"iterations", l.iterations},
                            {"rounds", l.rounds}};
  else
    j["strain_limiting"] = nullptr;
  std::printf("%s\n", j.dump().c_str());
  s.printed = true;
}

// ---- the Lua side: each function's upvalue 1 is the Session ----

Session& session(lua_State* L) { return *static_cast<Session*>(lua_touserdata(L, lua_upvalueindex(1))); }

// Runs f, turning a C++ exception into a Lua error. Lua is C (errors are longjmps), so nothing with
// a destructor may be alive when lua_error jumps: arguments are checked before, messages copied.
// luaL_error without the location: these messages are about the command, not a line of Lua
int fail(lua_State* L, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  lua_pushvfstring(L, fmt, ap);
  va_end(ap);
  return lua_error(L);
}

template <class F>
int guarded(lua_State* L, F&& f) {
  char msg[2048];
  try {
    f();
    return 0;
  } catch (const std::exception& e) {
    std::snprintf(msg, sizeof msg, "%s", e.what());
  }
  lua_pushstring(L, msg);
  return lua_error(L);
}

int lua_step(lua_State* L) {
  const lua_Integer n = luaL_optinteger(L, 1, 1);
  if (n < 0) return fail(L, "step: expected a number of steps >= 0, got %I", n);
  Session& s = session(L);
  return guarded(L, [&] {
    if (s.paused)
      throw std::runtime_error(
          "step: paused; set(\"paused\", false) or click(\"Pause\") first (click(\"Step\") "
          "advances one step while paused)");
    for (lua_Integer i = 0; i < n; ++i) step_once(s);
  });
}

int lua_snapshot(lua_State* L) {
  size_t len = 0;
  const char* name = luaL_checklstring(L, 1, &len);
  const std::string_view v(name, len);
  if (v.empty() || v.find('/') != v.npos || v.find("..") != v.npos || v.find('\0') != v.npos)
    return fail(L, "snapshot: expected a file name without '/' or '..', got '%s'", name);
  Session& s = session(L);
  return guarded(L, [&] {
    std::string file(v);
    if (!file.ends_with(".png")) file += ".png";
    write_png((fs::path(s.opt.out) / file).string(), render(s));
  });
}

int lua_click(lua_State* L) {
  const char* label = luaL_checkstring(L, 1);
  Session& s = session(L);
  return guarded(L, [&] { click(s, label); });
}

int lua_stats(lua_State* L) {
  Session& s = session(L);
  return guarded(L, [&] { print_stats(s); });
}

int lua_quit(lua_State* L) {
  session(L).quit = true;  // after this line
  return 0;
}

int lua_set(lua_State* L) {
  const char* key = luaL_checkstring(L, 1);
  luaL_checkany(L, 2);
  Session& s = session(L);
  Scene& sc = s.scene();
  const std::string_view k(key);
  if (k == "wireframe" || k == "ground" || k == "overlay" || k == "paused") {
    if (!lua_isboolean(L, 2)) return fail(L, "set: %s: expected true or false, got %s", key, luaL_typename(L, 2));
    const bool v = lua_toboolean(L, 2);
    (k == "wireframe" ? sc.render.wireframe
     : k == "ground"  ? sc.render.ground
     : k == "overlay" ? sc.render.overlay
                      : s.paused) = v;
    return 0;
  }
  if (k == "solver" || k == "mode") {
    const char* v = lua_type(L, 2) == LUA_TSTRING ? lua_tostring(L, 2) : "";
    const std::string_view sv(v);
    if (k == "solver") {
      if (!find_strain_solver(sv)) {
        char known[256];  // copied: no std::string may be alive when fail() jumps
        std::snprintf(known, sizeof known, "%s", quoted_names(solver_names()).c_str());
        return fail(L, "set: solver: expected %s, got %s", known, luaL_tolstring(L, 2, nullptr));
      }
      return guarded(L, [&] { set_solver(s, v); });
    }
    const StrainModeEntry* mode = find_strain_mode(sv);
    if (!mode) {
      char known[256];
      std::snprintf(known, sizeof known, "%s", quoted_names(strain_mode_names()).c_str());
      return fail(L, "set: mode: expected %s, got %s", known, luaL_tolstring(L, 2, nullptr));
    }
    return guarded(L, [&] {
      SimDef def = sc.sim;
      for (auto& m : def.materials) m.limiting.mode = mode->mode;
      rebuild_or_explain(s, def, "mode");
    });
  }
  if (k == "strain_limits") {
    bool ok = lua_type(L, 2) == LUA_TTABLE && lua_rawlen(L, 2) == 2;
    double lim[2] = {0, 0};
    for (int i = 0; ok && i < 2; ++i) {
      ok = lua_rawgeti(L, 2, i + 1) == LUA_TNUMBER;
      lim[i] = lua_tonumber(L, -1);
      lua_pop(L, 1);
    }
    if (!ok) return fail(L, "set: strain_limits: expected {lo, hi} (two numbers, 0 < lo <= 1 <= hi)");
    return guarded(L, [&] {
      SimDef def = sc.sim;
      for (auto& m : def.materials) {
        m.strain_limits = std::array<double, 2>{lim[0], lim[1]};
        m.anisotropic.reset();  // isotropic limits replace a woven cloth's
      }
      rebuild_or_explain(s, def, "strain_limits");
    });
  }
  return fail(
      L, "set: unknown key '%s'; expected one of strain_limits, solver, mode, wireframe, ground, overlay, paused", key);
}

void open_commands(lua_State* L, Session& s) {
  const std::pair<const char*, lua_CFunction> fns[] = {{"step", lua_step},   {"snapshot", lua_snapshot},
                                                       {"set", lua_set},     {"click", lua_click},
                                                       {"stats", lua_stats}, {"quit", lua_quit}};
  for (const auto& [name, fn] : fns) {
    lua_pushlightuserdata(L, &s);
    lua_pushcclosure(L, fn, 1);
    lua_setglobal(L, name);
  }
}

// One line, located at its line of input ("stdin:1: ..." from the one-line chunk becomes "stdin:N: ...").
std::string error_line(std::string e, int line) {
  if (e.starts_with("stdin:1:")) e = "stdin:" + std::to_string(line) + ":" + e.substr(8);
  for (char& c : e)
    if (c == '\n' || c == '\r') c = ' ';
  return e;
}

}  // namespace

ReplSession::ReplSession(const ReplOptions& opt) : s_(std::make_unique<ReplSessionState>()) {
  Session& s = *s_;
  s.opt = opt;
  s.sim = std::make_unique<Simulation>(load_scene(opt.scene, opt.limits));
  std::error_code ec;
  fs::create_directories(opt.out, ec);
  if (ec || !fs::is_directory(opt.out))
    throw std::runtime_error("--out " + opt.out + ": cannot create directory: " + ec.message());
  measure_state(s.sim->model(), s.sim->state(), s.ov.strain);
  s.panel.solvers = solver_names();
}

ReplSession::~ReplSession() = default;

bool ReplSession::command(std::string line, int n) {
  Session& s = *s_;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  s.printed = false;
  std::string error;
  // a fresh state per command: nothing a command defines outlives it
  LuaSandbox lua(s.opt.limits);
  open_commands(lua.L(), s);
  if (lua.load(line, "stdin", error) && lua.call(0, 0, error)) {
    if (!s.printed) std::printf("ok\n");
  } else {
    std::printf("error: %s\n", error_line(error, n).c_str());
  }
  std::fflush(stdout);
  return !s.quit;
}

int repl_command(const ReplOptions& opt) {
  std::unique_ptr<ReplSession> session;
  try {
    session = std::make_unique<ReplSession>(opt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taut: %s\n", e.what());
    return 2;
  }
  std::string line;
  for (int n = 1; std::getline(std::cin, line); ++n)
    if (!session->command(line, n)) break;
  return 0;
}

}  // namespace taut
