#include "engine/solvers/solver.hpp"
#include "engine/stop.hpp"

#include <chrono>
#include <stdexcept>

#include "engine/timer.hpp"

namespace taut {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::Optimal:
      return "optimal";
    case SolveStatus::Infeasible:
      return "infeasible";
    case SolveStatus::IterationLimit:
      return "iteration_limit";
    case SolveStatus::NumericalFailure:
      return "numerical_failure";
  }
  return "unknown";
}

void record_result(SolveReport& r, const ProjectionProblem& p, const Points& x) {
  const ProblemCheck c = check_problem(p, x);
  r.objective = c.objective;
  r.max_violation = c.max_violation;
  r.flipped = c.flipped;
}

namespace {
constexpr double kGainPerFrameChange2 = 10.0;
}  // namespace

SolveReport project(ProjectionProblem& p, ProjectionSolver& solver, const SolverSettings& s, Points& x) {
  const Stopwatch clock;
  auto elapsed = [&] { return clock.seconds(); };
  if (solver.uses_frames()) update_frames(p, p.target);
  SolveReport out;
  out.solver = solver.name();
  out.rounds = 0;
  x = p.target;
  // Nothing to project: the targets already meet every limit and no triangle is flipped. This is
  // the common case in a simulation, and the answer is exact.
  {
    const ProblemCheck c = check_problem(p, x);
    if (c.max_violation <= 0.0 && c.max_row_violation <= 0.0 && c.flipped == 0) {
      out.status = SolveStatus::Optimal;
      out.rounds = 0;
      out.trace.push_back({elapsed(), 0.0, 0, 0.0, 0, 0, 0, 0});
      out.wall_s = elapsed();
      return out;
    }
  }
  Points xr;
  for (int round = 0; round < std::max(1, s.max_rounds); ++round) {
    check_stop();
    const double start = elapsed();
    xr = x;
    SolveReport r = solver.solve(p, xr, round > 0 || s.warm_first_round);
    // the first round solved again from a cold start; what the earlier try spent stays counted
    auto again_cold = [&] {
      const SolveReport first = r;
      xr = x;
      r = solver.solve(p, xr, false);
      r.iterations += first.iterations;
      r.rescued += first.rescued;
      r.numerics += first.numerics;
      r.phases += first.phases;
    };
    // the last step's duals led nowhere: the cold start decides
    if (round == 0 && s.warm_first_round && r.status != SolveStatus::Optimal) again_cold();
    if (round == 0 && r.status == SolveStatus::Infeasible && solver.uses_frames() &&
        p.fallback.rows() == p.num_points()) {
      // the targets' frames admit nothing: solve again with the frames of the fallback positions
      update_frames(p, p.fallback);
      again_cold();
    }
    for (auto& tp : r.trace) {
      tp.wall_s += start;
      tp.round = round;
    }
    out.trace.insert(out.trace.end(), r.trace.begin(), r.trace.end());
    out.iterations += r.iterations;
    out.rescued += r.rescued;
    out.numerics += r.numerics;
    out.phases += r.phases;
    out.rounds = round + 1;
    if (r.status != SolveStatus::Optimal) {
      if (round == 0) {
        x = xr;
        out.status = r.status;
        out.message = r.message;
        out.offending = r.offending;
        out.certificate_force = r.certificate_force;
        out.objective = r.objective;
        out.max_violation = r.max_violation;
        out.flipped = r.flipped;
        break;
      }
      // a later round failed: the previous round's solution is feasible and stays
      out.message = "round " + std::to_string(round) + " ended " + to_string(r.status) + " (" + r.message +
                    "); kept round " + std::to_string(round - 1);
      break;
    }
    // A later round may only lower the objective, and may not flip a triangle: each round lets an
    // element turn by a bounded angle, and many rounds could carry a light auxiliary vertex (and
    // its triangle) over; the paper's guarantee is about one projection from the step's frames.
    const bool improved = round == 0 || (r.objective < out.objective && r.flipped <= out.flipped);
    const bool small = round > 0 && out.objective - r.objective <= s.round_tolerance * out.objective;
    if (improved) {
      x = xr;
      out.status = r.status;
      out.objective = r.objective;
      out.max_violation = r.max_violation;
      out.flipped = r.flipped;
    }
    if (!solver.uses_frames() || small || !improved) break;
    // The next round's relative gain was 0.25 to 2.5 times the square of the largest change of an
    // element's frame (Frobenius norm of R_new - R_old), measured on 2,048-triangle sheets hanging
    // at [0.999, 1.001] and carrying 500 times their weight: a round whose frames moved less than
    // that bound allows (with a margin of 4 over the largest ratio) is not worth its iterations.
    const double change = update_frames(p, x);
    if (change < 1e-12) break;  // same frames, same problem
    if (kGainPerFrameChange2 * change * change < s.round_tolerance) break;
  }
  out.wall_s = elapsed();
  return out;
}

}  // namespace taut
