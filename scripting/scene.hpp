#pragma once
// A loaded scene: the simulation definition, how to render it, and its optional per-step script.
// docs/scenes.md documents the format.
#include <array>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "engine/step/model.hpp"
#include "engine/step/state.hpp"
#include "scripting/sandbox.hpp"

namespace taut {

struct CameraDef {
  std::optional<Vec3> eye, target;  // m; absent: framed automatically
  Vec3 up{0.0, 1.0, 0.0};
  double fov = 40.0;  // degrees, vertical
};

struct RenderDef {
  bool enabled = true;
  int every = 1;  // steps between frames (frame 0 is the initial state)
  int width = 1280, height = 720;
  bool overlay = true;
  bool ground = true;
  std::optional<double> ground_height;  // m; default: below the initial state by its extent
  bool wireframe = false;
  bool solver_plot = false;  // overlay: the last strain solve's violation (log10) against its iterations
  std::optional<std::array<double, 2>> strain_range;  // heatmap range; default: the strain limits
  // what the heatmap shows: "strain" (the dominant singular value), "stretch_u" / "stretch_v"
  // (stretch along the rest x axis / the axis across it, in each triangle's plane), "speed" (m/s) or
  // "contacts" (faces with a vertex in a contact of the step)
  std::string scalar = "strain";
  std::optional<std::array<double, 2>> speed_range;  // m/s; default: 0 to the frame's fastest
  CameraDef camera;
};

struct Scene {
  std::string name;
  std::string path;
  SimDef sim;
  RenderDef render;
};

// Bad input in a scene; the message starts with file:line.
struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What one on_step call moved: pins by group index, obstacles by index into Model::obstacles.
struct ScriptMotion {
  std::vector<std::pair<int, PinTransform>> pins, obstacles;
  // set_pin_transform and set_obstacle_transform for each
  void apply(const Model& model, State& state) const;
};

// The script behind a scene, kept alive for its per-step callback.
class SceneScript {
 public:
  // on_step_line: where on_step is defined (its results have no source lines of their own)
  SceneScript(std::unique_ptr<LuaSandbox> lua, std::string file, int on_step_ref, std::vector<std::string> pin_names,
              std::vector<std::string> obstacle_names = {}, int on_step_line = 0);
  bool has_on_step() const { return on_step_ref_ >= 0; }
  // Calls on_step(t, step) for the step that ends at time t; returns the pin and obstacle motions.
  // Throws SceneError.
  ScriptMotion on_step(double t, int step);

 private:
  std::unique_ptr<LuaSandbox> lua_;
  std::string file_;
  int on_step_ref_;
  std::vector<std::string> pin_names_, obstacle_names_;
  int on_step_line_;
};

struct LoadedScene {
  Scene scene;
  std::unique_ptr<SceneScript> script;
};

// Reads, runs and validates a scene script. Throws SceneError (bad scene) or std::runtime_error
// (file cannot be read).
LoadedScene load_scene(const std::string& path, const SandboxLimits& limits = {});
// The same from a string, `path` naming it in messages.
LoadedScene load_scene_source(const std::string& source, const std::string& path, const SandboxLimits& limits = {});

}  // namespace taut
