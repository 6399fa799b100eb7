#pragma once
// What one step did, stage by stage (report.json's steps[], docs/report.md).
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/collision/response.hpp"
#include "engine/dynamics/backward_euler.hpp"
#include "engine/measure/strain.hpp"
#include "engine/solvers/solver.hpp"

namespace taut {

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

}  // namespace taut
