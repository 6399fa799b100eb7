#include "engine/solvers/solver.hpp"
#include "engine/stop.hpp"

#include <chrono>
#include <cstdio>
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

// What an earlier try of a solve spent, counted in the one that answers.
void absorb(SolveReport& into, const SolveReport& earlier) {
  into.iterations += earlier.iterations;
  into.rescued += earlier.rescued;
  into.numerics += earlier.numerics;
  into.phases += earlier.phases;
}

// A round's solve into the projection's report: its trace (times from the projection's start,
// `start` s when the solve began) and its counts.
void add_round(SolveReport& out, SolveReport& r, double start, int round) {
  for (auto& tp : r.trace) {
    tp.wall_s += start;
    tp.round = round;
  }
  out.trace.insert(out.trace.end(), r.trace.begin(), r.trace.end());
  absorb(out, r);
}

// Whether the problem has constraints built about frames: lower LMIs (Kovalsky's convex subset of
// sigma_min >= s_min) and woven triangles' frame rows. A certificate of infeasibility then covers
// those subsets only. `moving`: only frames that update_frames moves (not fixed_frame ones).
bool has_frame_built(const ProjectionProblem& p, bool moving) {
  for (const ProjElement& e : p.elements)
    if (e.lower && !(moving && e.fixed_frame)) return true;
  for (const LinearRow& r : p.rows)
    if (r.frame) return true;
  return false;
}

// The problem without its frame-built constraints: the lower LMIs and the frame rows are convex
// subsets of what they stand for, so dropping them only enlarges the feasible set, while the upper
// LMIs (exact), the plain rows and the pins stay. `source[k]` is the element of p behind the
// relaxation's element k (elements left with no LMI are dropped).
ProjectionProblem upper_relaxation(const ProjectionProblem& p, std::vector<int>& source) {
  ProjectionProblem q;
  q.mass = p.mass;
  q.target = p.target;
  q.fixed = p.fixed;
  q.metric = p.metric;
  source.clear();
  for (size_t k = 0; k < p.elements.size(); ++k) {
    if (!p.elements[k].upper) continue;
    q.elements.push_back(p.elements[k]);
    q.elements.back().lower = false;
    source.push_back(int(k));
  }
  for (const LinearRow& r : p.rows)
    if (!r.frame) q.rows.push_back(r);
  return q;
}
}  // namespace

// The next round gained 0.77 to 1.23 times its first-order price (frame_round_gain) on the sheets
// measured (issue 18's hanging sheets, the twist, sheets stretched to 1.3 times): a round is left
// out only where this multiple of its price is below round_tolerance.
constexpr double kRoundPriceMargin = 1.5;

bool another_round_pays(double binding_change, double round_tolerance) {
  return kGainPerFrameChange2 * binding_change * binding_change >= round_tolerance;
}

bool priced_round_pays(double gain, double objective, double round_tolerance) {
  return kRoundPriceMargin * gain >= round_tolerance * objective;
}

bool has_frame_rows(const ProjectionProblem& p) {
  for (const LinearRow& r : p.rows)
    if (r.frame) return true;
  return false;
}

double frame_round_gain(const ProjectionProblem& p, const std::vector<Mat3>& old, const std::vector<Mat3>& z,
                        const Points& x) {
  double gain = 0;
  for (size_t k = 0; k < p.elements.size(); ++k) {
    const ProjElement& e = p.elements[k];
    if (!e.lower || e.fixed_frame) continue;
    const Mat3 F = element_F(e, x);
    const Mat3 d = (e.frame - old[k]).transpose() * F;  // R_new^T F - R_old^T F
    gain += z[k].cwiseProduct(0.5 * (d + d.transpose())).sum();
  }
  return 2 * gain;
}

SolveReport project(ProjectionProblem& p, ProjectionSolver& solver, const SolverSettings& s, Points& x,
                    ProjectionProblem* kept, const Points* first_frames, const Points* retry_frames) {
  const Stopwatch clock;
  auto elapsed = [&] { return clock.seconds(); };
  if (solver.uses_frames()) update_frames(p, first_frames ? *first_frames : p.target);
  if (kept) *kept = p;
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
  // Loose rounds (ProjectionSolver::refines): a round whose frames move on is only a step towards
  // the next, so each is solved to round_solve_tolerance and the round kept goes on to the full
  // tolerance at the end. Its iterate then ends where a full solve of the same convex problem would.
  const double loose_tolerance = std::max(s.round_solve_tolerance, s.tolerance);
  const bool loose = solver.refines() && solver.uses_frames() && s.max_rounds > 1 && loose_tolerance > s.tolerance;
  bool last_loose = false;  // the last solve stopped at loose_tolerance
  auto solve_round = [&](const ProjectionProblem& q, Points& xq, bool warm) {
    SolveReport r = loose ? solver.solve_loose(q, xq, warm, loose_tolerance) : solver.solve(q, xq, warm);
    last_loose = loose && r.rescued == 0;  // (a rescue solves in full)
    return r;
  };
  FrameSet kept_frames;     // the frames x was solved in, where that solve was loose
  bool kept_loose = false;  // x is a loose solve's answer ...
  bool kept_last = false;   // ... and the solver's last solve was that one (refine goes on from it)
  int kept_round = 0;
  Points xr;
  for (int round = 0; round < std::max(1, s.max_rounds); ++round) {
    check_stop();
    const double start = elapsed();
    const bool from_first = round == 0 && first_frames;
    xr = from_first ? *first_frames : x;
    SolveReport r = solve_round(p, xr, round > 0 || s.warm_first_round || from_first);
    // the first round solved again from a cold start; what the earlier try spent stays counted
    auto again_cold = [&] {
      const SolveReport first = r;
      xr = x;
      r = solve_round(p, xr, false);
      absorb(r, first);
    };
    // the last step's duals led nowhere: the cold start decides
    if (round == 0 && s.warm_first_round && r.status != SolveStatus::Optimal) again_cold();
    if (round == 0 && r.status == SolveStatus::Infeasible && retry_frames && solver.uses_frames()) {
      // the first frames admit nothing: the caller's positions next, kept where optimal with no
      // triangle turned over (otherwise the fallback's and the relaxation's decide, below)
      const SolveReport targets = r;
      update_frames(p, *retry_frames);
      xr = x;
      r = solve_round(p, xr, false);
      if (r.status != SolveStatus::Optimal || r.flipped > 0) {
        const SolveReport tried = r;
        r = targets;
        absorb(r, tried);
        update_frames(p, first_frames ? *first_frames : p.target);
      } else {
        absorb(r, targets);
      }
    }
    if (round == 0 && r.status == SolveStatus::Infeasible && solver.uses_frames() &&
        p.fallback.rows() == p.num_points()) {
      // the targets' frames admit nothing: solve again with the frames of the fallback positions
      update_frames(p, p.fallback);
      again_cold();
    }
    if (round == 0 && r.status == SolveStatus::Infeasible && solver.uses_frames() && has_frame_built(p, true)) {
      // Every frame tried admits nothing, which proves nothing about the limits themselves (a
      // sheet swept round a fast obstacle turns its elements further in a step than the frames
      // allow). The relaxation decides: infeasible, it certifies that the problem is too;
      // feasible, its solution's frames are tried last (issue 17).
      std::vector<int> source;
      const ProjectionProblem q = upper_relaxation(p, source);
      Points xq = x;
      const SolveReport rq = solver.solve(q, xq, false);
      last_loose = false;
      const SolveReport before = r;
      if (rq.status == SolveStatus::Infeasible) {  // (the relaxation has no frame-built constraint)
        r = rq;
        r.proven = true;
        for (int& k : r.offending) k = source[size_t(k)];
        // (ipm's message begins "the constraints cannot all be met")
        const std::string head = "the constraints ";
        r.message = "even the upper limits, pins and rows alone " +
                    (rq.message.rfind(head, 0) == 0 ? rq.message.substr(head.size()) : ": " + rq.message);
        absorb(r, before);
      } else if (rq.status == SolveStatus::Optimal || rq.status == SolveStatus::IterationLimit) {
        update_frames(p, xq);
        xr = x;
        r = solve_round(p, xr, false);
        r.numerics.relaxed_frames += 1;
        if (r.status == SolveStatus::Infeasible)
          r.message =
              "no frames tried (the targets', the step start's, and those of a solution of the upper "
              "limits, pins and rows alone, which can all be met) make the lower limits' convex subset "
              "feasible, so the limits themselves are not proven infeasible; for the last frames, " +
              r.message;
        absorb(r, before);
        absorb(r, rq);
      } else {
        r.message += " (for the frames' convex subsets; not proven for the limits: the relaxation without them ended " +
                     std::string(to_string(rq.status)) + ")";
        absorb(r, rq);
      }
    }
    // a certificate against no frame-built constraint is one against the problem itself
    if (round == 0 && r.status == SolveStatus::Infeasible && !r.proven) r.proven = !has_frame_built(p, false);
    add_round(out, r, start, round);
    out.rounds = round + 1;
    if (r.status != SolveStatus::Optimal) {
      if (round == 0) {
        if (kept) *kept = p;
        x = xr;
        out.status = r.status;
        out.message = r.message;
        out.offending = r.offending;
        out.certificate_force = r.certificate_force;
        out.proven = r.proven;
        out.objective = r.objective;
        out.max_violation = r.max_violation;
        out.flipped = r.flipped;
        break;
      }
      // a later round failed: the previous round's solution is feasible and stays
      kept_last = false;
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
      if (kept) *kept = p;
      x = xr;
      out.status = r.status;
      out.objective = r.objective;
      out.max_violation = r.max_violation;
      out.flipped = r.flipped;
      kept_loose = last_loose;
      kept_last = true;
      kept_round = round;
      if (kept_loose) kept_frames = frames_of(p);
    } else {
      kept_last = false;
    }
    if (!solver.uses_frames() || small || !improved) break;
    // The next round's relative gain was 0.25 to 2.5 times the square of the largest change of an
    // element's frame (Frobenius norm of R_new - R_old), measured on 2,048-triangle sheets hanging
    // at [0.999, 1.001] and carrying 500 times their weight: a round whose frames moved less than
    // that bound allows (with a margin of 4 over the largest ratio) is not worth its iterations.
    double binding = 0;
    // the duals of x's solve price the frames' turn (frame_round_gain); not where SDPA answered
    // or frame rows (a woven cloth's) turn too, whose duals this leaves out
    std::vector<Mat3> z;
    const bool last_round = round + 1 >= std::max(1, s.max_rounds);
    const bool priced =
        s.price_rounds && !last_round && r.rescued == 0 && !has_frame_rows(p) && solver.lower_duals(p, z);
    std::vector<Mat3> before;
    if (priced)
      for (const ProjElement& e : p.elements) before.push_back(e.frame);
    const double change = update_frames(p, x, &binding);
    if (change < 1e-12) break;  // same frames, same problem
    // only the frames of constraints that bind at x can lower the objective (update_frames)
    if (!another_round_pays(binding, s.round_tolerance)) break;
    // a round is solved only where its first-order gain could reach round_tolerance, the gain
    // that would otherwise stop the rounds after it
    if (priced && !priced_round_pays(frame_round_gain(p, before, z, x), out.objective, s.round_tolerance)) break;
  }
  if (kept_loose && out.status == SolveStatus::Optimal) {
    // the kept round to the full tolerance, in its own frames; p then holds what the rounds left
    // in it, as without loose rounds (the next round's frames, where they moved on)
    const FrameSet left = frames_of(p);
    set_frames(p, kept_frames);
    const double start = elapsed();
    Points xf = x;
    SolveReport r = kept_last ? solver.refine(p, xf) : solver.solve(p, xf, true);
    if (r.status != SolveStatus::Optimal) {
      const SolveReport first = r;
      xf = x;
      r = solver.solve(p, xf, false);
      absorb(r, first);
    }
    add_round(out, r, start, kept_round);
    if (r.status == SolveStatus::Optimal) {
      x = xf;
      out.objective = r.objective;
      out.max_violation = r.max_violation;
      out.flipped = r.flipped;
    } else {
      // x met the limits to round_solve_tolerance only: say so rather than call it optimal
      out.status = r.status;
      char tol[32];
      std::snprintf(tol, sizeof tol, "%.0e", loose_tolerance);
      out.message = "round " + std::to_string(kept_round) + " met the limits to " + tol + ", but refining it to " +
                    "the full tolerance ended " + to_string(r.status) + " (" + r.message + ")";
      out.offending = r.offending;
      out.proven = false;
      record_result(out, p, x);
    }
    set_frames(p, left);
  }
  out.wall_s = elapsed();
  return out;
}

}  // namespace taut
