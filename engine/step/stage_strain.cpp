#include <algorithm>

#include "engine/projection/strain_problem.hpp"
#include "engine/registry.hpp"
#include "engine/solvers/local.hpp"
#include "engine/step/explain.hpp"
#include "engine/step/stages.hpp"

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

void add_to_report(LimitReport& r, SolveReport& sr, const std::string& solver, StrainMode mode, int zones) {
  r.solver = solver;
  r.mode = strain_mode_name(mode);
  if (int(sr.status) > int(r.status)) {
    r.status = sr.status;
    r.message = sr.message;
  }
  r.iterations += sr.iterations;
  r.rescued += sr.rescued;
  r.numerics += sr.numerics;
  r.rounds += sr.rounds;
  r.zones += zones;
  r.max_violation = std::max(r.max_violation, sr.max_violation);
  r.flipped += sr.flipped;
  r.objective += sr.objective;
  r.trace = std::move(sr.trace);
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
    l.solver = make_solver(mat.limiting.solver, l.settings);
    l.must_meet = find_strain_solver(mat.limiting.solver)->promises.meets_limits;
    limiters_.push_back(std::move(l));
  }
}

void StrainStage::run(const Model& model, State& state, StepContext& ctx, StepReport& report) {
  LimitReport& r = report.limiting;
  r.active = true;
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
    Points x;
    SolveReport sr;
    int zones = 0;
    if (def.mode == StrainMode::Local)
      sr = project_local(p, *l.solver, l.settings, LocalSettings{}, x, &zones);
    else
      sr = project(p, *l.solver, l.settings, x);
    // a solver that promises the limits fails the step where it does not meet them; narain, the
    // baseline, promises nothing and says so in its status
    if (sr.status != SolveStatus::Optimal && l.must_meet)
      throw StepError(state.step, "strain", failure_message(model, l.mesh, *l.solver, sr, p));
    if (!x.topRows(mi.num_vertices).allFinite())
      throw StepError(state.step, "strain", "mesh '" + mi.name + "': positions are not finite");
    ctx.candidate.middleRows(mi.first_vertex, mi.num_vertices) = x.topRows(mi.num_vertices);
    add_to_report(r, sr, l.solver->name(), def.mode, zones);
  }
}

}  // namespace taut
