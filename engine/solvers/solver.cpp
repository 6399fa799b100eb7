#include "engine/solvers/solver.hpp"

#include <chrono>
#include <stdexcept>

#include "engine/blas.hpp"
#include "engine/solvers/ipm.hpp"
#include "engine/solvers/narain.hpp"
#include "engine/solvers/sdpa.hpp"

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

std::vector<std::string> solver_names() { return {"ipm", "sdpa", "narain"}; }

namespace {

// ipm, with SDPA as a second opinion on small problems where ipm breaks down numerically (its
// scaling or factorisation fails on nearly degenerate elements, as after a rigid-impact-zone
// fail-safe). SDPA is far slower, so only problems up to kFallbackElements elements go to it.
class IpmWithFallback : public ProjectionSolver {
 public:
  explicit IpmWithFallback(const SolverSettings& s) : ipm_(make_ipm_solver(s)), settings_(s) {}
  std::string name() const override { return "ipm"; }
  SolveReport solve(const ProjectionProblem& p, Points& x, bool warm) override {
    SolveReport r = ipm_->solve(p, x, warm);
    if (r.status != SolveStatus::NumericalFailure || p.elements.size() + p.rows.size() > kFallbackElements) return r;
    if (!sdpa_) sdpa_ = make_sdpa_solver(settings_);
    SolveReport f = sdpa_->solve(p, x, false);
    f.solver = "ipm";
    f.iterations += r.iterations;
    f.message = "ipm: " + r.message + "; solved by sdpa instead" + (f.message.empty() ? "" : ": " + f.message);
    return f;
  }

 private:
  static constexpr size_t kFallbackElements = 400;
  std::unique_ptr<ProjectionSolver> ipm_, sdpa_;
  SolverSettings settings_;
};

}  // namespace

std::unique_ptr<ProjectionSolver> make_solver(const std::string& name, const SolverSettings& s) {
  limit_blas_threads();
  if (name == "ipm") return std::make_unique<IpmWithFallback>(s);
  if (name == "sdpa") return make_sdpa_solver(s);
  if (name == "narain") return make_narain_solver(s);
  std::string known;
  for (const auto& n : solver_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown solver '" + name + "' (known: " + known + ")");
}

SolveReport project(ProjectionProblem& p, ProjectionSolver& solver, const SolverSettings& s, Points& x) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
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
    const double start = elapsed();
    xr = x;
    SolveReport r = solver.solve(p, xr, round > 0);
    if (round == 0 && r.status == SolveStatus::Infeasible && solver.uses_frames() &&
        p.fallback.rows() == p.num_points()) {
      // the targets' frames admit nothing: solve again with the frames of the fallback positions
      update_frames(p, p.fallback);
      const int its = r.iterations;
      xr = x;
      r = solver.solve(p, xr, false);
      r.iterations += its;
    }
    for (auto& tp : r.trace) {
      tp.wall_s += start;
      tp.round = round;
    }
    out.trace.insert(out.trace.end(), r.trace.begin(), r.trace.end());
    out.iterations += r.iterations;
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
    if (update_frames(p, x) < 1e-12) break;  // same frames, same problem
  }
  out.wall_s = elapsed();
  return out;
}

}  // namespace taut
