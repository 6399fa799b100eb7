#pragma once
// One time step as a fixed list of named stages, each timed (DESIGN.md section 1).
// The list is built once from the model: a stage the scene does not use is not in it.
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/collision/response.hpp"
#include "engine/dynamics/backward_euler.hpp"
#include "engine/measure/strain.hpp"
#include "engine/sim.hpp"
#include "engine/solvers/solver.hpp"

namespace taut {

struct State {
  Points x, v;    // positions (m) and velocities (m/s)
  Points target;  // end-of-step positions of pinned vertices (other rows unused)
  // obstacles: where they are, where they go over the next step (set_obstacle_transform, or their
  // own motion when the step starts and nothing set it)
  std::vector<Pose> obstacles, obstacle_target;
  std::vector<char> obstacle_scripted;
  double t = 0;  // s
  int step = 0;  // steps taken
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

struct StageTime {
  std::string name;
  double seconds;
};

// What the strain stage did in one step, over every strain-limited mesh.
struct LimitReport {
  bool active = false;
  std::string solver, mode;
  SolveStatus status = SolveStatus::Optimal;  // the worst over meshes
  int iterations = 0, rounds = 0, zones = 0;
  double max_violation = 0;  // after the projection, by the solver's check
  int flipped = 0;
  double objective = 0;  // sum m |x - x*|^2 moved by the projection
  std::string message;
  std::vector<TracePoint> trace;  // the last mesh's solve (for the overlay's plot)
};

struct StepReport {
  int step = 0;  // index of this step, from 0
  double t = 0;  // s, at the end of the step
  std::vector<StageTime> wall;
  double total = 0;  // s
  NewtonReport newton;
  LimitReport limiting;
  CollisionReport collisions;
  StrainStats strain;
};

// A failure during a run (not bad input): names the step and the stage.
struct StepError : std::runtime_error {
  StepError(int step, std::string stage, const std::string& what)
      : std::runtime_error("step " + std::to_string(step) + ", stage " + stage + ": " + what),
        step(step),
        stage(std::move(stage)) {}
  int step;
  std::string stage;
};

class Stepper {
 public:
  explicit Stepper(const Model& model);
  Stepper(const Stepper&) = delete;
  Stepper& operator=(const Stepper&) = delete;

  std::vector<std::string> stage_names() const;
  // Advances `state` by one step; throws StepError.
  StepReport step(const Model& model, State& state);
  // Strain of the current state (measured at the last step, or at construction for step 0).
  void measure(const Model& model, const State& state, StrainStats& stats);
  const std::vector<ElementStrain>& tri_strain() const { return tri_strain_; }
  const std::vector<ElementStrain>& tet_strain() const { return tet_strain_; }

 private:
  struct Stage {
    std::string name;
    std::function<void(const Model&, State&, StepReport&)> run;
  };
  struct Limiter {
    int mesh;
    std::unique_ptr<ProjectionSolver> solver;
    SolverSettings settings;
  };
  void limit_strain(const Model& model, State& state, LimitReport& r);
  std::unique_ptr<CollisionHandler> collider_;
  std::vector<Stage> stages_;
  std::vector<Limiter> limiters_;
  BackwardEuler integrator_;
  Points x0_, candidate_, ref_normals_;
  // the end of the last step that met every strain limit with nothing flipped (see limit_strain)
  Points valid_;
  int valid_step_ = 0;  // the step count (State::step) valid_ was taken at
  static constexpr double kValidViolation = 1e-6;
  static constexpr int kValidSteps = 10;  // older than this, a cloth may have turned since
  std::vector<ElementStrain> tri_strain_, tet_strain_;
};

}  // namespace taut
