#pragma once
// The projection both contact responses solve, zone by zone (solvers/local.hpp), and the test of
// whether its result may be kept.
#include <memory>

#include "engine/projection/problem.hpp"
#include "engine/solvers/local.hpp"
#include "engine/solvers/solver.hpp"

namespace taut {

struct ZoneProjection {
  std::unique_ptr<ProjectionSolver> solver;
  SolverSettings settings;
  LocalSettings local;
};
// ipm at its default tolerance, one frame round, zones grown by rings 2, 4, 8, 16.
ZoneProjection make_zone_projection();

// A zone solve the response keeps: optimal, or stopped at its iteration limit with its contact rows
// met (rows_met), the strain limits it left unmet going on to the next step's strain stage.
inline bool accepted(SolveStatus s) { return s == SolveStatus::Optimal || s == SolveStatus::IterationLimit; }

// Whether the contact rows (from `first` on) hold at x, within a hundredth of the gap.
bool rows_met(const ProjectionProblem& p, size_t first, const Points& x, double gap);

}  // namespace taut
