#pragma once
// Offscreen rendering of meshes with a per-triangle strain heatmap, and a Dear ImGui overlay.
// Input is plain data (no engine types), so anything that has triangles can be drawn.
#include <array>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "render/headless.hpp"
#include "render/image.hpp"

namespace taut {

struct DrawMesh {
  std::vector<float> xyz;             // 3 per vertex
  std::vector<int> tris;              // 3 per triangle
  std::vector<float> strain;          // per triangle: the value the heatmap shows (1 = rest)
  std::vector<std::uint8_t> flipped;  // per triangle; may be empty
  // a rigid obstacle: shaded in kObstacleColour (strain and flipped unused), with sharp edges kept
  // sharp (a box's faces), and left out of the wireframe
  bool obstacle = false;
};

struct Camera {
  std::array<float, 3> eye{0, 0, 3}, target{0, 0, 0}, up{0, 1, 0};
  float fov = 40.0f;  // degrees, vertical
};

struct FrameSpec {
  int width = 1280, height = 720;
  Camera camera;
  float strain_lo = 0.9f, strain_hi = 1.1f;  // heatmap: lo blue, 1 white, hi red
  // what the values are: the colour bar's title; a sequential scalar (speed) goes white at
  // strain_lo to red at strain_hi instead of blue-white-red about 1
  std::string scalar_label = "strain";
  bool sequential = false;
  bool ground = true;
  float ground_height = 0.0f;   // m
  float ground_extent = 10.0f;  // m, half the side of the ground square
  bool wireframe = false;
};

// Controls drawn under the statistics (taut repl clicks them). The panel edits these in place
// when a click lands on one; the caller applies the change.
struct OverlayPanel {
  bool paused = false, wireframe = false, ground = true;
  int solver = 0;                    // index into solvers (radio buttons)
  std::vector<std::string> solvers;  // the caller fills it (taut repl: the engine's registry)
  int step_presses = 0;              // "Step" presses the caller has not handled yet
};

struct Overlay {
  std::string title;
  std::vector<std::pair<std::string, std::string>> rows;  // label, value
  bool colour_bar = true;
  OverlayPanel* panel = nullptr;  // none: no controls
  // optional: a small plot of the last solve's error against time (values in the order of the trace)
  std::vector<float> plot;
  std::string plot_label;
};

// Where a control of the panel was drawn in the last frame, in pixels from the top left.
struct ControlRect {
  std::string label;
  float x0, y0, x1, y1;
};

// The heatmap's colour for a strain value (sRGB, 0..1).
std::array<float, 3> heatmap_colour(float strain, float lo, float hi);
// The colour of a value as `spec` shows it: heatmap_colour, or white to red for a sequential scalar.
struct FrameSpec;
std::array<float, 3> scalar_colour(float value, const FrameSpec& spec);
// Colour of flipped triangles.
inline constexpr std::array<float, 3> kFlippedColour{0.1f, 0.9f, 0.25f};
// Colour of obstacles: a warm grey, apart from the heatmap's blue-white-red and the background.
inline constexpr std::array<float, 3> kObstacleColour{0.62f, 0.56f, 0.48f};

class Renderer {
 public:
  // Needs a current context (HeadlessContext); throws RenderError.
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  Image render(const std::vector<DrawMesh>& meshes, const FrameSpec& spec, const Overlay* overlay);

  // A left click at (x, y), as a mouse would make it: pressed over the point in one ImGui frame,
  // released in the next, then the pointer leaves. The next render() with an overlay processes it.
  void queue_click(float x, float y);
  // The panel's controls as the last render() with a panel drew them.
  const std::vector<ControlRect>& control_rects() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace taut
