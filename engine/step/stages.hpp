#pragma once
// The stages of a step (DESIGN.md section 1), each in a file of its own (stage_NAME.cpp). They run
// in the order Stepper lists them (step.cpp): integrate, strain, collide, finish, measure; a stage
// the model does not need is left out of the list.
#include <memory>
#include <vector>

#include "engine/collision/response.hpp"
#include "engine/dynamics/backward_euler.hpp"
#include "engine/solvers/solver.hpp"
#include "engine/step/report.hpp"
#include "engine/step/state.hpp"

namespace taut {

// A vertex the collision stage pushed off an obstacle, and the most velocity along the contact's
// normal the step may leave it: what it had before the response, or the obstacle's own. The
// response's positions stand; only the part of the push that restores the gap (a pair found
// within half the thickness pushed out to all of it) stays out of the velocity. Without it, a
// sheet landing on a box at dt 1/2000 s left at about (thickness / 2) / dt and hopped.
struct VelocityCap {
  int vertex;
  Vec3 normal;  // unit, away from the obstacle
  double cap;   // m/s
};

// What one step's stages hand each other; nothing here outlives the step.
struct StepContext {
  Points x0;                               // positions at the start of the step
  Points candidate;                        // the end-of-step positions so far, refined stage by stage
  Points ref_normals;                      // triangle normals at the start, against which "flipped" is measured
  std::vector<VelocityCap> velocity_caps;  // set by the collide stage, applied by finish
  // The collide stage will project the whole problem, every strain limit with the step's contacts,
  // from the strain stage's answer (ContactResponse::projects_whole): set before the stages run.
  bool collisions_project_whole = false;
};

// Backward Euler (dynamics/backward_euler.hpp) from the state into ctx.candidate; moves the
// obstacles that nothing scripted along their own paths.
class IntegrateStage {
 public:
  explicit IntegrateStage(const Model& model) : integrator_(model) {}
  void run(const Model& model, State& state, StepContext& ctx, StepReport& r);

 private:
  BackwardEuler integrator_;  // keeps only its symbolic factorisation between steps
};

// Projects every strain-limited mesh's candidate onto its limits (the paper's 4.1 and 5.1).
class StrainStage {
 public:
  static bool needed(const Model& model);
  explicit StrainStage(const Model& model);
  void run(const Model& model, State& state, StepContext& ctx, StepReport& r);

 private:
  struct Limiter {
    int mesh;
    std::unique_ptr<ProjectionSolver> solver;
    SolverSettings settings;
    bool must_meet;  // the solver promises the limits (registry.hpp)
    bool metric;     // projects in M + dt^2 K (the material asks and the solver takes a metric)
    // what the mesh carries from step to step (auto's counts, the duals) is in State::strain_memory
  };
  std::vector<Limiter> limiters_;
};

// Continuous collision detection and response (collision/response.hpp); its detection time is
// reported as the sub-stage "ccd". With a response that alternates with the strain stage (iiz+sl,
// registry.hpp), a collision-free result that breaks the limits is strain-limited by `strain` and
// detected and responded to again, until both hold or collisions.alternations.
class CollideStage {
 public:
  static bool needed(const Model& model) { return bool(model.collisions); }
  CollideStage(const Model& model, StrainStage* strain);
  void run(const Model& model, State& state, StepContext& ctx, StepReport& r);
  void start_whole_step() { handler_.start_whole_step(); }
  bool projects_whole() const { return handler_.projects_whole(); }

 private:
  CollisionHandler handler_;
  StrainStage* strain_;  // null: no alternation (not asked for, or no mesh is strain-limited)
  Points before_;        // the candidate before the response (kept only for its buffer)
};

// Takes the candidate as the new state: velocities from the positions, obstacles at their targets.
void finish_stage(const Model& model, State& state, StepContext& ctx, StepReport& r);
// Strain of the new state against the step's start normals; remembers it when it met the limits;
// the step's verdict (verdict.hpp), which fails the step when the model is strict.
void measure_stage(const Model& model, State& state, StepContext& ctx, StepReport& r);

}  // namespace taut
