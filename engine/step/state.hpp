#pragma once
// Everything a run carries from one step to the next (DESIGN.md section 1): saving and restoring a
// State restores the run exactly. Stages keep nothing of their own across steps; what one step's
// stages hand each other lives in StepContext (stages.hpp) and ends with the step.
#include <vector>

#include "engine/measure/strain.hpp"
#include "engine/step/model.hpp"

namespace taut {

// The end of the last step that met every strain limit with nothing flipped: the strain stage
// takes its reference from there when a step starts outside the limits (stage_strain.cpp).
struct ValidConfiguration {
  Points x;      // empty until a step has met the limits
  int step = 0;  // State::step when it was taken
};
// A step counts as within the limits at this violation (far above ipm's tolerance of 1e-8 on
// sigma, far below anything a user sees).
constexpr double kValidViolation = 1e-6;
// Older than this many steps, a cloth may have turned since, and its frames would mislead.
constexpr int kValidSteps = 10;

// What the strain stage carries from one step to the next for one strain-limited mesh (issue 18):
// auto mode's counts, and the duals its next whole-mesh projection starts from.
struct StrainMemory {
  int global_iterations = 0;  // iterations of the mesh's last global projection (auto's estimate); 0: none yet
  double at_limit_share = 0;  // share of its elements at a limit after the last projection
  int global_hold = 0;        // auto: steps left that go global at once
  std::vector<double> duals;  // the last global projection's duals (ProjectionSolver::save_duals); empty: none
  Points correction;          // that projection's answer less its targets, per point; empty: none
};

struct State {
  Points x, v;    // positions (m) and velocities (m/s)
  Points target;  // end-of-step positions of pinned vertices (other rows unused)
  // obstacles: where they are, where they go over the next step (set_obstacle_transform, or their
  // own motion when the step starts and nothing set it)
  std::vector<Pose> obstacles, obstacle_target;
  std::vector<char> obstacle_scripted;
  // pin groups moved by set_pin_transform: where each is (world = R rest + t) and where the next
  // step takes it, so that substeps move it rigidly along the way (flagged for the next step only)
  std::vector<Pose> pin_poses, pin_target_poses;
  std::vector<char> pin_scripted;
  double t = 0;  // s
  int step = 0;  // steps taken
  ValidConfiguration last_valid;
  // each element's strain at x, measured at the end of the last step (or by measure_state)
  std::vector<ElementStrain> tri_strain, tet_strain;
  std::vector<StrainMemory> strain_memory;  // per mesh (empty until the strain stage runs)
};

State initial_state(const Model& model);

// Scripted motion of a pin group: its rest positions rotated by `angle` (rad) about `axis`
// through `center`, then translated.
struct PinTransform {
  Vec3 translate = Vec3::Zero();
  Vec3 axis = Vec3::UnitZ();
  double angle = 0.0;
  Vec3 center = Vec3::Zero();
};
void set_pin_transform(const Model& model, State& state, int group, const PinTransform& tf);
// The same for an obstacle's pose at the end of the next step, relative to its pose at t = 0.
void set_obstacle_transform(const Model& model, State& state, int obstacle, const PinTransform& tf);

// Kinetic, gravitational (against the initial positions) and elastic energy (membrane, bending,
// solids) of the state, J: what a run without driving input must not gain.
double mechanical_energy(const Model& model, const State& state);
double mechanical_energy(const Model& model, const Points& x, const Points& v);

// Strain of the current state against its own normals (nothing counts as flipped), into
// state.tri_strain / tet_strain and `stats`: the initial state, or a state whose model was rebuilt.
void measure_state(const Model& model, State& state, StrainStats& stats);

}  // namespace taut
