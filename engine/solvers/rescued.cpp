#include "engine/solvers/rescued.hpp"

namespace taut {

SolveReport RescuedSolver::solve(const ProjectionProblem& p, Points& x, bool warm) {
  SolveReport r = primary_->solve(p, x, warm);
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
