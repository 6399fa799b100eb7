#pragma once
// One interface and one report for every projection solver (DESIGN.md sections 4 and 5).
#include <memory>
#include <string>
#include <vector>

#include "engine/projection/problem.hpp"

namespace taut {

enum class SolveStatus { Optimal, Infeasible, IterationLimit, NumericalFailure };
const char* to_string(SolveStatus s);

// One row of a solver's trace: where the iterate stands after each iteration.
struct TracePoint {
  double wall_s;         // since the solve (or the whole projection) started
  double max_violation;  // over elements, of the current positions
  int flipped;
  double objective;            // sum m_i |x_i - x*_i|^2 of the current positions
  double primal_residual = 0;  // solver's own measures where it has them (ipm: scaled residuals, gap)
  double dual_residual = 0;
  double gap = 0;
  int round = 0;  // Kovalsky round (frames), from 0
};

// Numerical trouble a solve met and got past (issue 17: no silent rescue).
struct SolveNumerics {
  int shifted = 0;    // ipm: factorisations that needed a diagonal shift to succeed
  int shortened = 0;  // ipm: steps halved because the next iterate's scaling failed
  // projections whose frames came from a solution of the upper limits, pins and rows alone, after
  // every other frame tried admitted nothing (project(), issue 17)
  int relaxed_frames = 0;
  SolveNumerics& operator+=(const SolveNumerics& o) {
    shifted += o.shifted;
    shortened += o.shortened;
    relaxed_frames += o.relaxed_frames;
    return *this;
  }
};

// Where a solve's wall time went (ipm; other solvers leave it zero). Seconds, summed over the
// solve's iterations; `total` less the phases is the rest (start, stopping tests).
struct SolvePhases {
  double setup = 0;       // structure and CHOLMOD's symbolic analysis (once per structure)
  double residuals = 0;   // primal and dual residuals
  double check = 0;       // the trace's violation and flipped count
  double scale = 0;       // Nesterov-Todd scalings of every cone
  double assemble = 0;    // the normal matrix, element by element
  double factor = 0;      // its numeric factorisation
  double solves = 0;      // its triangular solves (two per iteration)
  double directions = 0;  // the rest of the predictor and corrector (right-hand sides, step lengths)
  double total = 0;       // the whole solve
  SolvePhases& operator+=(const SolvePhases& o) {
    setup += o.setup;
    residuals += o.residuals;
    check += o.check;
    scale += o.scale;
    assemble += o.assemble;
    factor += o.factor;
    solves += o.solves;
    directions += o.directions;
    total += o.total;
    return *this;
  }
};

struct SolveReport {
  std::string solver;
  SolveStatus status = SolveStatus::NumericalFailure;
  int iterations = 0;  // solver iterations over all rounds
  int rescued = 0;     // solves that a second solver answered after this one failed (RescuedSolver)
  SolveNumerics numerics;
  SolvePhases phases;
  int rounds = 1;  // frame rounds
  double wall_s = 0;
  double objective = 0;
  double max_violation = 0;
  int flipped = 0;
  std::vector<int> offending;  // infeasible: elements (indices into the problem) that cannot be met
  // infeasible (ipm): per point, the force that the certificate of infeasibility puts on it where
  // it is fixed (0 where it is free), relative to the largest force that any one constraint of
  // the certificate puts on a point. Freeing a point can help only where this is not ~0. Empty
  // when the solver does not say.
  std::vector<double> certificate_force;
  // infeasible: whether the certificate holds for the limits themselves. A certificate against
  // the lower LMIs, the determinant LMIs or the frame rows is one against convex subsets built
  // about frames, and says nothing of what other frames admit (project() tries the relaxation
  // without them to decide).
  bool proven = false;
  std::string message;  // human-readable detail for a status other than optimal
  std::vector<TracePoint> trace;
};

struct SolverSettings {
  double tolerance = 1e-8;        // ipm/sdpa: relative residuals and gap
  int max_iterations = 100;       // per solve (narain: total inner CG iterations)
  int narain_inner = 10;          // narain: CG iterations per sub-solve (ARCSim's 10)
  double narain_mu = 1e3;         // narain: fixed penalty
  int max_rounds = 10;            // Kovalsky frame rounds
  double round_tolerance = 1e-3;  // stop rounds when the objective falls by less than this, relatively
  // ... or before a round whose first-order gain, priced by the last solve's duals, is less than
  // that (frame_round_gain; solvers that hold lower_duals, problems without frame rows)
  bool price_rounds = true;
  // The first round starts from the duals the solver holds from its last solve of a problem of the
  // same structure (in a simulation: the last step's); ipm only, and solved again cold when that
  // start does not reach optimal. For the strain stage's whole-mesh projections (stage_strain.cpp).
  bool warm_first_round = false;
  // Loose rounds: Kovalsky rounds are solved to this tolerance (relative residuals and gap) and the
  // round kept is then refined to `tolerance` (ProjectionSolver::refines). Off (every round to
  // `tolerance`) where it is not above `tolerance`, as by default: the rounds' path then changes
  // (docs/solvers.md, "Loose rounds").
  double round_solve_tolerance = 0;
  bool verbose = false;
};

class ProjectionSolver {
 public:
  virtual ~ProjectionSolver() = default;
  virtual std::string name() const = 0;
  // Solves from the targets (or warm-starts from x when `warm`); writes every point's position into x.
  // Never leaves non-finite values in x: on failure x holds the best iterate or the targets.
  virtual SolveReport solve(const ProjectionProblem& p, Points& x, bool warm) = 0;
  // Whether the solver uses the elements' frames (then project() runs Kovalsky rounds).
  virtual bool uses_frames() const { return true; }
  // Loose rounds: a Kovalsky round whose frames move on is only a step towards the next, so
  // project() solves each round to a looser tolerance and carries the one it keeps on to the
  // settings' tolerance by refine(). A solver that refines() keeps its iterate for that; the
  // others solve every round in full (these defaults).
  virtual bool refines() const { return false; }
  virtual SolveReport solve_loose(const ProjectionProblem& p, Points& x, bool warm, double /*tolerance*/) {
    return solve(p, x, warm);
  }
  // Goes on from where the last solve_loose of p stopped (x as it left it) to the settings'
  // tolerance; solves warm from x when it holds no such iterate.
  virtual SolveReport refine(const ProjectionProblem& p, Points& x) { return solve(p, x, true); }
  // A warm start across calls that the caller keeps (a simulation's State): the duals of the last
  // solve when it ended optimal (empty otherwise, and for solvers without one), and, before a
  // call, the duals to start from instead of whatever the solver holds (empty: none). The next
  // solve uses them when `warm` asks for it and its problem has their structure.
  virtual std::vector<double> save_duals() const { return {}; }
  virtual void restore_duals(const std::vector<double>& /*duals*/) {}
  // The duals of the lower LMIs of the last solve of p, per element (zero where it has none), where
  // the solver holds them; false otherwise.
  virtual bool lower_duals(const ProjectionProblem& /*p*/, std::vector<Mat3>& /*z*/) const { return false; }
};

// Fills the report's objective, max_violation and flipped from the final positions (every solver's
// last word on its result comes from the same check).
void record_result(SolveReport& r, const ProjectionProblem& p, const Points& x);

// Whether another Kovalsky round can pay: `binding_change` is the largest change of a binding
// frame (update_frames), compared against the relative objective gain worth a round.
bool another_round_pays(double binding_change, double round_tolerance);
// Whether p has rows built about frames (a woven cloth's), whose turn frame_round_gain leaves out.
bool has_frame_rows(const ProjectionProblem& p);

// The first-order objective gain of moving p's elements' frames on from `old` (theirs before
// update_frames) at x, the solution in the old frames, with z the lower LMIs' duals there
// (ProjectionSolver::lower_duals): each lower LMI's slack at x grows by
// sym(R_new^T F) - sym(R_old^T F), and its dual prices that, so the gain is
// 2 sum_k <Z_k, sym(R_new^T F_k) - sym(R_old^T F_k)> (2: the objective is sum m |dx|^2, twice
// the Lagrangian's quadratic). Measured, the next round gained 0.77 to 1.23 times this.
double frame_round_gain(const ProjectionProblem& p, const std::vector<Mat3>& old, const std::vector<Mat3>& z,
                        const Points& x);
// Whether a round priced at `gain` (frame_round_gain) can pay: it could reach round_tolerance of
// the objective, with the margin the measured ratios of actual to priced gains ask for.
bool priced_round_pays(double gain, double objective, double round_tolerance);

// Solvers are made by name through the registry (engine/registry.hpp: make_solver).

// Kovalsky rounds around a solver: frames from the targets, solve, frames from the solution,
// solve again, until the objective stops falling (or max_rounds). The trace spans all rounds.
// `kept`, when given, receives the convex problem x was solved in: p with the frames of the round
// whose answer was kept (p itself may by then hold the next round's frames). Solved again as it
// is (ProjectionSolver::solve, no rounds), it measures a solver's accuracy apart from the path its
// rounds took, which on a non-convex target (a sheet that must buckle) decides which answer they
// reach (taut bench strain). `first_frames`, when given, are the positions the first round takes
// its frames from instead of the targets, and starts from (a round that goes on from an earlier
// answer: warm, with the duals the solver holds where the problem's structure is the same).
// `retry_frames`, when given, are the positions whose frames are tried next where the first
// frames admit nothing (before the fallback's and the relaxation's).
SolveReport project(ProjectionProblem& p, ProjectionSolver& solver, const SolverSettings& s, Points& x,
                    ProjectionProblem* kept = nullptr, const Points* first_frames = nullptr,
                    const Points* retry_frames = nullptr);

}  // namespace taut
