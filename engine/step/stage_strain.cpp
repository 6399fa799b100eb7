#include <algorithm>
#include <cmath>

#include "engine/projection/strain_problem.hpp"
#include "engine/registry.hpp"
#include "engine/solvers/local.hpp"
#include "engine/step/explain.hpp"
#include "engine/step/stages.hpp"
#include "engine/step/state.hpp"

namespace taut {

namespace {

bool limited(const MaterialDef& mat) { return mat.strain_limits && mat.limiting.enabled; }

// Pins this close to what the limits allow (relative) explain a numerical failure.
constexpr double kAtLimit = 1e-3;
// How many of an infeasible problem's elements a message names before "...".
constexpr size_t kNamedElements = 8;

std::string failure_message(const Model& model, int mesh, const ProjectionSolver& solver, const SolveReport& sr,
                            const ProjectionProblem& p) {
  std::string msg =
      "mesh '" + model.meshes[size_t(mesh)].name + "': " + solver.name() + " " + to_string(sr.status) + ": ";
  // an infeasible problem says first what conflicts, where that can be worked out
  // (a numerical failure with pins at the limit is the same conflict, met where no interior is left)
  const std::string why = sr.status == SolveStatus::Infeasible         ? explain_pins(model, mesh, p)
                          : sr.status == SolveStatus::NumericalFailure ? explain_pins(model, mesh, p, kAtLimit)
                                                                       : "";
  msg += why.empty() ? sr.message : why + " (" + sr.message + ")";
  if (!sr.offending.empty()) {
    msg += " (elements";
    for (size_t i = 0; i < std::min(sr.offending.size(), kNamedElements); ++i) {
      msg += ' ';
      msg += std::to_string(p.elements[sr.offending[i]].source);
    }
    msg += sr.offending.size() > kNamedElements ? " ...)" : ")";
  }
  return msg;
}

void add_to_report(LimitReport& r, SolveReport& sr, const std::string& solver, StrainMode mode,
                   const LocalOutcome& oc) {
  r.solver = solver;
  r.mode = strain_mode_name(mode);
  const std::string used = mode == StrainMode::Global || oc.went_global ? "global" : "local";
  r.mode_used = r.mode_used.empty() || r.mode_used == used ? used : "local+global";
  if (oc.went_global) r.why_global = oc.why_global;
  r.zone_elements += oc.zone_elements;
  if (int(sr.status) > int(r.status)) {
    r.status = sr.status;
    r.message = sr.message;
  }
  r.iterations += sr.iterations;
  r.rescued += sr.rescued;
  r.numerics += sr.numerics;
  r.phases += sr.phases;
  r.rounds += sr.rounds;
  r.zones += oc.zones;
  r.max_violation = std::max(r.max_violation, sr.max_violation);
  r.flipped += sr.flipped;
  r.objective += sr.objective;
  r.trace = std::move(sr.trace);
}

// Elements at a limit after the projection: within this share of the limits' width of s_max or
// s_min (a solved element at its limit is there to about the solver's tolerance).
constexpr double kAtLimitWidth = 1e-2;

// Auto mode: a step whose last projection left more than this share of its elements at a limit
// goes global at once. Measured on two 2,048-triangle sheets hanging by two corners (limits
// [0.999, 1.001]; density 50 kg/m^2): local passes beat a global projection only while fewer than
// about 15% of the elements were at a limit, and from about 30% on their zones grew over most of
// the sheet before the work rule sent them global, a step's local work wasted.
constexpr double kGlobalAtLimitShare = 0.25;
// Auto mode: after a step whose local zones were abandoned for their cost, this many steps go
// global at once before local is tried again, so that the work wasted is spread over them. On
// the 18,432-triangle sheet at [0.99, 1.01] fewer than 25% of the elements were at a limit, yet
// every step's zones outgrew the global estimate from step 8 on: without the hold, each step paid
// for its local passes and then for the global projection (auto's median 14.6 s per step over 24
// steps, global's 9.6 s over 29; with the hold 9.9 s over 24).
constexpr int kGlobalHold = 4;

// Local and auto modes: after two passes of one ring, a zone's rings double from pass to pass
// (1, 1, 2, 4, ...). A pinned sheet under tight limits pushes each pass's projection one ring
// further out; with one ring per pass, a 2,048-triangle sheet at [0.999, 1.001] took 13 passes and
// 4.7 s per step, doubling from the second pass 5 passes and 1.6 s (medians of 20 steps); but
// hanging_cloth, which needs two passes, then took 30 ms instead of 20 (its second pass solved
// zones two rings wider).
constexpr int kRingFactor = 2, kRingFactorFrom = 2;

int count_at_limit(const ProjectionProblem& p, const Points& x) {
  int n = 0;
  for (const ProjElement& e : p.elements) {
    const ElementCheck c = check_element(e, x);
    const double band = kAtLimitWidth * (e.s_max - e.s_min);
    if ((e.upper && c.sigma_max >= e.s_max - band) || (e.lower && c.sigma_min <= e.s_min + band)) ++n;
  }
  return n;
}

}  // namespace

bool StrainStage::needed(const Model& model) {
  for (const MeshInfo& mi : model.meshes)
    if (limited(model.materials[mi.material])) return true;
  return false;
}

StrainStage::StrainStage(const Model& model) {
  for (size_t m = 0; m < model.meshes.size(); ++m) {
    const MaterialDef& mat = model.materials[model.meshes[m].material];
    if (!limited(mat)) continue;
    Limiter l;
    l.mesh = int(m);
    l.settings.tolerance = mat.limiting.tolerance;
    l.settings.max_iterations = mat.limiting.max_iterations;
    l.settings.max_rounds = mat.limiting.max_rounds;
    l.settings.round_solve_tolerance = mat.limiting.round_tolerance;
    // a whole-mesh projection is close to the last step's: ipm starts from its duals (solver.hpp).
    // Measured over 16 steps of 2,048-triangle sheets: median ipm iterations 26 to 24 at limits
    // [0.999, 1.001], 16 to 13.5 at 500 times the default density.
    l.settings.warm_first_round = true;
    l.solver = make_solver(mat.limiting.solver, l.settings);
    l.must_meet = find_strain_solver(mat.limiting.solver)->promises.meets_limits;
    l.metric = mat.limiting.incremental_metric && find_strain_solver(mat.limiting.solver)->takes_metric;
    limiters_.push_back(std::move(l));
  }
}

void StrainStage::run(const Model& model, State& state, StepContext& ctx, StepReport& report) {
  LimitReport& r = report.limiting;
  r.active = true;
  const double energy_before = mechanical_energy(model, ctx.candidate, (ctx.candidate - ctx.x0) / model.dt);
  for (auto& l : limiters_) {
    const MeshInfo& mi = model.meshes[l.mesh];
    const StrainLimitingDef& def = model.materials[mi.material].limiting;
    // A step that starts outside the limits or with triangles turned over (after a collision
    // projection that had to leave the strain constraints out) takes its reference, the normals
    // that say which triangles are flipped and the fallback frames, from the last configuration
    // that met the limits, if that is recent. With static pins that configuration is feasible
    // for its own frames, where the frames of a start that breaks the limits may admit nothing,
    // and a triangle the collision projection turned over is turned back.
    const ValidConfiguration& valid = state.last_valid;
    const bool recent =
        valid.x.rows() == ctx.x0.rows() && state.step >= valid.step && state.step - valid.step <= kValidSteps;
    ProjectionProblem p = strain_problem(model, l.mesh, recent ? valid.x : ctx.x0, ctx.candidate, def.aux_mass);
    if (l.metric) p.metric = elastic_metric(model, l.mesh, ctx.candidate);
    r.metric = l.metric ? "incremental" : "mass";
    Points x;
    SolveReport sr;
    LocalOutcome oc;
    // what the last step left: auto's counts and the duals of its last global projection (State,
    // so that a restored run continues exactly as the uninterrupted one)
    if (state.strain_memory.size() != model.meshes.size()) state.strain_memory.resize(model.meshes.size());
    StrainMemory& mem = state.strain_memory[size_t(l.mesh)];
    l.solver->restore_duals(mem.duals);
    const bool held_global = def.mode == StrainMode::Auto && mem.global_hold > 0;
    // The last step's correction added to these targets predicts the answer (a hanging or
    // draping sheet's changes little from step to step): a whole-mesh projection's first round
    // takes its frames from there and starts there, with the last step's duals, and the targets'
    // frames are tried next where the guess's admit nothing. Measured (2,048 triangles, global, 40
    // steps, ipm iterations, with ipm's warm-dual lift): [0.999, 1.001] 830 -> 464, the second
    // round then needed in 4 steps instead of 39; 500 times the density 446 -> 403.
    Points guess;
    if (l.solver->uses_frames() && mem.correction.rows() == p.num_points()) guess = p.target + mem.correction;
    const Points* first = guess.rows() > 0 ? &guess : nullptr;
    // Where the collide stage projects the whole problem from this answer, every strain limit
    // with the contacts (sdp's hold in a fast obstacle's substeps), that projection's answer is
    // the step's, and this one is only its target and its frames: a whole-mesh projection in one
    // frame round, whatever the mode, which meets every limit as local zones and later rounds do.
    // Later rounds only lower this objective (by at least round_tolerance); they took a third of
    // the strain stage's iterations in issue 17's substeps, and local zones there took four
    // times a global round's (docs/collisions.md, "The strain stage under a whole projection").
    const bool under_whole = ctx.collisions_project_whole && l.must_meet;
    const bool go_global = def.mode == StrainMode::Global || held_global || under_whole ||
                           (def.mode == StrainMode::Auto && mem.at_limit_share > kGlobalAtLimitShare);
    if (mem.global_hold > 0) --mem.global_hold;
    if (go_global) {
      if (def.mode != StrainMode::Global) {
        oc.went_global = true;
        oc.why_global = under_whole ? "the collide stage projects the whole problem from this answer"
                        : held_global
                            ? "local zones outgrew a global projection's cost within the last " +
                                  std::to_string(kGlobalHold + 1) + " steps"
                            : "the last step left " + std::to_string(int(std::lround(100 * mem.at_limit_share))) +
                                  "% of the elements at a limit";
      }
      SolverSettings settings = l.settings;
      if (under_whole && settings.max_rounds > 1) {
        settings.max_rounds = 1;
        ++r.single_round;
      }
      sr = project(p, *l.solver, settings, x, nullptr, first, first ? &p.target : nullptr);
    } else {
      LocalSettings ls;
      ls.auto_global = def.mode == StrainMode::Auto;
      ls.ring_factor = kRingFactor;
      ls.ring_factor_from = kRingFactorFrom;
      if (mem.global_iterations > 0) ls.global_iterations = mem.global_iterations;
      // (auto going global after local passes: the zones' solves replaced the duals ipm held)
      ls.whole_duals = &mem.duals;
      ls.whole_guess = first;
      sr = project_local(p, *l.solver, l.settings, ls, x, nullptr, nullptr, &oc);
    }
    // (a projection that had nothing to do says nothing about the cost of the next one)
    if (go_global && sr.iterations > 0) mem.global_iterations = sr.iterations;
    if (oc.went_global && oc.global_iterations > 0) mem.global_iterations = oc.global_iterations;
    if (oc.went_global && !go_global && oc.zones > 0) mem.global_hold = kGlobalHold;  // local work was wasted
    // the next step's whole-mesh projection starts from these (a local step's zones leave none)
    mem.duals = go_global || oc.went_global ? l.solver->save_duals() : std::vector<double>{};
    mem.correction = (go_global || oc.went_global) && sr.status == SolveStatus::Optimal && x.allFinite()
                         ? Points(x - p.target)
                         : Points{};
    const int at_limit = count_at_limit(p, x);
    mem.at_limit_share = p.elements.empty() ? 0.0 : double(at_limit) / double(p.elements.size());
    r.at_limit += at_limit;
    // a solver that promises the limits fails the step where it does not meet them; narain, the
    // baseline, promises nothing and says so in its status
    if (sr.status != SolveStatus::Optimal && l.must_meet)
      throw StepError(state.step, "strain", failure_message(model, l.mesh, *l.solver, sr, p));
    if (!x.topRows(mi.num_vertices).allFinite())
      throw StepError(state.step, "strain", "mesh '" + mi.name + "': positions are not finite");
    ctx.candidate.middleRows(mi.first_vertex, mi.num_vertices) = x.topRows(mi.num_vertices);
    add_to_report(r, sr, l.solver->name(), def.mode, oc);
  }
  r.energy_change = mechanical_energy(model, ctx.candidate, (ctx.candidate - ctx.x0) / model.dt) - energy_before;
}

}  // namespace taut
