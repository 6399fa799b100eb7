#pragma once
// From simulation state to what the renderer draws: meshes with strain per face, the camera,
// the heatmap range and the overlay.
#include <vector>

#include "engine/step/step.hpp"
#include "render/renderer.hpp"
#include "scripting/scene.hpp"

namespace taut {

// The simulated meshes with the value the heatmap shows per face (render.scalar: strain by
// default), then every obstacle's body at its pose in `state`.
// "contacts" marks the faces with a vertex among `contact_vertices` (sorted).
std::vector<DrawMesh> draw_meshes(const Model& model, const State& state, const std::string& scalar = "strain",
                                  const std::vector<int>& contact_vertices = {});
// A speed heatmap without render.speed_range spans 0 to the frame's fastest face.
void fit_scalar_range(FrameSpec& spec, const RenderDef& r, const std::vector<DrawMesh>& meshes);
// Camera, heatmap range and ground, fixed for a run (from the scene, or framed on the initial
// state, obstacles included).
FrameSpec frame_spec(const Scene& scene, const Model& model);

struct OverlayStats {
  int frame = 0;
  int step = 0;
  double t = 0;
  StrainStats strain;
  int newton_iterations = 0;
  LimitReport limiting;
  std::string limiting_status;  // report.json's strain_limiting.status (never "optimal" on a broken step)
  bool held = true;             // the step's verdict
  CollisionReport collisions;   // the "contacts" row, when active
  std::vector<StageTime> wall;
};
Overlay make_overlay(const Scene& scene, const OverlayStats& s);

}  // namespace taut
