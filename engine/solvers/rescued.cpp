#include "engine/solvers/rescued.hpp"

namespace taut {

SolveReport RescuedSolver::solve(const ProjectionProblem& p, Points& x, bool warm) {
  return rescued(p, x, primary_->solve(p, x, warm));
}

SolveReport RescuedSolver::solve_loose(const ProjectionProblem& p, Points& x, bool warm, double tolerance) {
  return rescued(p, x, primary_->solve_loose(p, x, warm, tolerance));
}

SolveReport RescuedSolver::refine(const ProjectionProblem& p, Points& x) {
  return rescued(p, x, primary_->refine(p, x));
}

SolveReport RescuedSolver::rescued(const ProjectionProblem& p, Points& x, SolveReport r) {
  if (r.status != SolveStatus::NumericalFailure || p.elements.size() + p.rows.size() > max_size_) return r;
  if (!rescue_) rescue_ = make_rescue_();
  SolveReport f = rescue_->solve(p, x, false);
  f.solver = primary_->name();
  f.iterations += r.iterations;
  f.rescued = r.rescued + 1;
  f.numerics += r.numerics;
  f.phases += r.phases;
  f.message = primary_->name() + ": " + r.message + "; solved by " + rescue_->name() + " instead" +
              (f.message.empty() ? "" : ": " + f.message);
  return f;
}

}  // namespace taut
