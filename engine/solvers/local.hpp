#pragma once
// Local strain limiting (the paper's section 5.1, DESIGN.md section 2): elements that violate
// their limits (or are flipped) seed SL zones; zones that share points merge; each zone grows by
// one ring of neighbouring elements and is projected on its own with everything else held where
// it is; repeat until no element violates. The extreme case, one zone over the whole mesh, is
// global strain limiting.
#include "engine/solvers/solver.hpp"

namespace taut {

struct LocalSettings {
  int max_passes = 50;  // detection passes before giving up (status iteration_limit)
  // an element violates when its violation exceeds this multiple of the solver tolerance (a
  // solved zone meets its limits to about the tolerance, so it must not be detected again)
  double detect_factor = 10.0;
  // rings of neighbours a zone grows by around new seeds: `rings` in the first pass, multiplied by
  // `ring_factor` in each later one (a push that must travel far, as when a pinned sheet is struck,
  // then takes a few passes instead of one per ring)
  int rings = 1;
  int ring_factor = 1;
  int ring_factor_from = 1;  // the first pass whose rings are multiplied (0-based; 1: from the second)
  // an infeasible zone grows only when its certificate puts at least this share of its largest
  // single force on a held (not pinned) point (SolveReport::certificate_force)
  double held_force_share = 1e-2;
  // Auto mode (issue 18): local zones while they are cheaper than one projection of the whole
  // problem, decided from counts only (never wall time, so that a run is reproducible). With
  // `auto_global`, the call projects the whole problem instead (project(), from the targets) when
  // the first pass's zones cover more than `global_share` of the elements, or once the zones'
  // work (elements times ipm iterations, summed over every zone solved) exceeds `global_work`
  // times that of a whole projection, estimated as elements times `global_iterations`.
  bool auto_global = false;
  double global_share = 0.5;
  double global_work = 0.5;
  int global_iterations = 30;
  // When `max_passes` run out with elements still outside their limits, project the whole problem
  // (project(), from the targets) and keep its answer where it is optimal; otherwise the local
  // answer stays, with status iteration_limit, as without this.
  bool whole_when_exhausted = false;
  // Project the whole problem first (project(), from the targets) and keep its answer where it is
  // optimal; otherwise go on with the zones as without this (sdp, after an earlier call of the same
  // step ran out of passes: its zones grew towards the whole problem and ended there).
  bool whole_at_once = false;
  // Where the call projects the whole problem (auto_global, whole_when_exhausted), it starts from
  // these when given: the duals of an earlier solve of the whole problem (restore_duals) and a
  // guess of the answer whose frames the first round takes (project()'s first_frames; the
  // targets' frames are tried next where the guess's admit nothing).
  const std::vector<double>* whole_duals = nullptr;
  const Points* whole_guess = nullptr;
  // Deferred rounds: while passes still grow zones, each zone is solved in one frame round (its
  // answer meets the limits: the rounds only lower the objective), and once no element is left
  // outside its limits the zones solved, merged where they share points, get their Kovalsky
  // rounds from there in one last pass. A zone that a later pass grows would otherwise spend
  // its rounds on an answer that the larger zone's solve replaces. After that pass, any further
  // pass solves its zones with all their rounds.
  bool defer_rounds = true;
};

// What a call of project_local did, beyond its SolveReport.
struct LocalOutcome {
  int zones = 0;               // zones solved over all passes
  long zone_elements = 0;      // their elements, summed
  long work = 0;               // their elements times their solver iterations, summed
  bool went_global = false;    // auto: the whole problem was projected instead
  bool whole_finish = false;   // whole_when_exhausted: the whole problem's projection was tried
  bool whole_kept = false;     // ... and its optimal answer kept
  bool whole_at_once = false;  // whole_at_once: the whole problem's projection was optimal and kept
  int global_iterations = 0;   // that projection's own iterations (the next estimate)
  std::string why_global;      // which rule sent it there
};

// Writes every point's position into x. The report's `rounds` counts passes, and `zones` the zones
// solved over all passes. The trace has one point per pass, measured on the whole problem.
//
// `zone_memory`, when given, carries zones from one call to the next on a problem whose elements
// keep their indices (more may be appended): per element, whether it is in a zone. Its elements
// start in zones, so a zone that a new seed reaches is solved at the size an earlier call grew it
// to, instead of growing there again pass by pass; zones no seed reaches are not solved. On
// return it holds this call's zones.
SolveReport project_local(ProjectionProblem& p, ProjectionSolver& solver, const SolverSettings& s,
                          const LocalSettings& ls, Points& x, int* zones = nullptr,
                          std::vector<char>* zone_memory = nullptr, LocalOutcome* outcome = nullptr);

}  // namespace taut
