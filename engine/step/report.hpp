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
  std::string metric;      // "incremental" (M + dt^2 K) or "mass" (Eq. 1), the last mesh's
  std::string mode_used;   // local or global (auto decides per step; local+global over meshes or substeps)
  std::string why_global;  // auto: the rule that chose global
  long zone_elements = 0;  // local: elements over every zone solved
  int at_limit = 0;        // elements at a limit after the projection (within 1% of the limits' width)
  SolveStatus status = SolveStatus::Optimal;  // the worst over meshes
  int iterations = 0, rounds = 0, zones = 0;
  // whole-mesh projections in one frame round, whatever the mode, because the collide stage
  // re-projects every limit from their answer (StepContext::collisions_project_whole)
  int single_round = 0;
  int rescued = 0;           // solves SDPA answered after ipm failed numerically
  SolveNumerics numerics;    // trouble the solves got past (solver.hpp)
  SolvePhases phases;        // where the solves' time went (ipm)
  double max_violation = 0;  // after the projection, by the solver's check
  int flipped = 0;
  double objective = 0;  // sum m |x - x*|^2 (+ the metric's d^T K d) moved by the projection
  // J: mechanical energy after the projection minus before it, velocities (x - x0) / dt on both
  // sides. Eq. 1's mass metric ignores the elastic energy, so where the limits push against stiff
  // elastic forces a projection can add energy (docs/report.md).
  double energy_change = 0;
  std::string message;
  std::vector<TracePoint> trace;  // the last mesh's solve (for the overlay's plot)
};

// Whether the step's guarantees held on its end state (check_step, verdict.hpp).
struct ElementBreach {
  std::string mesh;
  bool triangle = true;  // else a tetrahedron
  int element = 0;       // its index among its mesh's triangles (or tetrahedra)
  double sigma_min = 0, sigma_max = 0;
  double violation = 0;  // how far outside [s_min, s_max]
  bool flipped = false;
};

struct StepVerdict {
  bool contacts = true, inversion = true, strain = true;  // each guarantee held
  int remaining = 0;                                      // contacts left (collision scenes)
  int flipped = 0;                                        // strain-limited elements turned over
  double max_violation = 0;                               // over every enforced limit
  std::vector<ElementBreach> worst;                       // the elements that broke strain or inversion
  std::vector<std::string> used;      // what the step needed beyond its first try (fallback, rescue, fail-safe)
  bool collisions_fell_back = false;  // the collision stage reported a fallback level, the fail-safe or a solver status
  bool held() const { return contacts && inversion && strain; }
  // "strain limits: max violation 0.43 (mesh 'sheet' triangle 12, sigma 0.95..1.48); ..." (empty when held)
  std::string broken() const;
  // The stage whose result broke the first broken guarantee: collide when the collision stage
  // had to relax the projection or leave contacts, else strain.
  std::string stage() const;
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
  StepVerdict verdict;
  int substeps = 1;          // how many the step's end state took (more than 1: planned, or a retry)
  int substeps_planned = 1;  // how many it started with (substeps.hpp)
  int substeps_finest = 1;   // the shortest of them is dt / this (pieces that broke were split)
  double discarded = 0;      // s: tries that did not stand (included in total)
  double energy = 0;         // J: mechanical_energy (state.hpp) at the end of the step
};

// A failure during a run (not bad input): names the step and the stage.
struct StepError : std::runtime_error {
  StepError(int step, std::string stage, const std::string& what)
      : std::runtime_error("step " + std::to_string(step) + ", stage " + stage + ": " + what),
        step(step),
        stage(std::move(stage)),
        detail(what) {}
  int step;
  std::string stage;
  std::string detail;  // the message without "step N, stage S: "
};

}  // namespace taut
