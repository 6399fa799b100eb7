#include "engine/step/step.hpp"
#include "engine/stop.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <optional>

#include "engine/step/substeps.hpp"
#include "engine/timer.hpp"

namespace taut {

Stepper::Stepper(const Model& model) : integrate_(model) {
  if (StrainStage::needed(model)) strain_.emplace(model);
  if (CollideStage::needed(model)) collide_.emplace(model, strain_ ? &*strain_ : nullptr);
  // the stages, in the order they run
  stages_.push_back({"integrate", [this](auto&... a) { integrate_.run(a...); }});
  if (strain_) stages_.push_back({"strain", [this](auto&... a) { strain_->run(a...); }});
  if (collide_)
    stages_.push_back({"collide", [this](auto&... a) { collide_->run(a...); }, "ccd",
                       [](const StepReport& r) { return r.collisions.ccd_s; }});
  stages_.push_back({"finish", finish_stage});
  stages_.push_back({"measure", measure_stage});
}

std::vector<std::string> Stepper::stage_names() const {
  std::vector<std::string> names;
  for (const auto& s : stages_) names.push_back(s.name);
  return names;
}

StepReport Stepper::attempt(const Model& model, State& state) {
  using clock = std::chrono::steady_clock;
  StepReport r;
  r.step = state.step;
  const auto start = clock::now();
  ctx_.collisions_project_whole = collide_ && collide_->projects_whole();
  for (const auto& stage : stages_) {
    check_stop();
    const auto t0 = clock::now();
    stage.run(model, state, ctx_, r);
    const double secs = std::chrono::duration<double>(clock::now() - t0).count();
    const double part = stage.part ? stage.part_seconds(r) : 0.0;
    if (stage.part) r.wall.push_back({stage.part, part});
    r.wall.push_back({stage.name, secs - part});
  }
  r.total = std::chrono::duration<double>(clock::now() - start).count();
  r.t = state.t;
  return r;
}

namespace {

std::string fmt_seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g s", s);
  return buf;
}

Pose interpolate(const Pose& a, const Pose& b, double s) {
  Pose p;
  p.R = Eigen::Quaterniond(a.R).slerp(s, Eigen::Quaterniond(b.R)).toRotationMatrix();
  p.t = (1 - s) * a.t + s * b.t;
  return p;
}

// One step's report from its substeps' reports, in order: counts and times add up, worst cases
// are kept, the end state's measures are the last substep's, and the verdict holds only where
// every substep's did.
void add_substep(StepReport& total, const StepReport& r, bool first) {
  if (first) {
    const int step = total.step;
    total = r;
    total.step = step;
    return;
  }
  for (size_t k = 0; k < total.wall.size() && k < r.wall.size(); ++k) total.wall[k].seconds += r.wall[k].seconds;
  total.total += r.total;
  total.energy = r.energy;
  NewtonReport& n = total.newton;
  n.iterations += r.newton.iterations;
  n.converged = n.converged && r.newton.converged;
  n.stationary = n.stationary || r.newton.stationary;
  n.capped = n.capped || r.newton.capped;
  n.linearised = n.linearised || r.newton.linearised;
  n.update = r.newton.update;
  n.objective = r.newton.objective;
  n.line_search_cuts += r.newton.line_search_cuts;
  n.extrapolations += r.newton.extrapolations;
  n.projected_factorisations += r.newton.projected_factorisations;
  n.factorisations += r.newton.factorisations;
  LimitReport& l = total.limiting;
  if (int(r.limiting.status) > int(l.status)) {
    l.status = r.limiting.status;
    l.message = r.limiting.message;
  }
  l.iterations += r.limiting.iterations;
  l.rounds += r.limiting.rounds;
  l.single_round += r.limiting.single_round;
  l.zones += r.limiting.zones;
  l.zone_elements += r.limiting.zone_elements;
  l.at_limit = r.limiting.at_limit;
  if (l.mode_used.empty() || l.mode_used == r.limiting.mode_used)
    l.mode_used = r.limiting.mode_used;
  else if (!r.limiting.mode_used.empty())
    l.mode_used = "local+global";
  if (!r.limiting.why_global.empty()) l.why_global = r.limiting.why_global;
  l.rescued += r.limiting.rescued;
  l.numerics += r.limiting.numerics;
  l.phases += r.limiting.phases;
  l.max_violation = std::max(l.max_violation, r.limiting.max_violation);
  l.flipped = std::max(l.flipped, r.limiting.flipped);
  l.objective += r.limiting.objective;
  l.energy_change += r.limiting.energy_change;
  if (!r.limiting.trace.empty()) l.trace = r.limiting.trace;
  // each substep's contacts remaining at its end count
  const int remaining = total.collisions.remaining + r.collisions.remaining;
  accumulate(total.collisions, r.collisions);
  total.collisions.remaining = remaining;
  const int flipped = std::max(total.strain.flipped, r.strain.flipped);
  total.strain = r.strain;
  total.strain.flipped = flipped;
  StepVerdict& v = total.verdict;
  v.contacts = v.contacts && r.verdict.contacts;
  v.inversion = v.inversion && r.verdict.inversion;
  v.strain = v.strain && r.verdict.strain;
  v.remaining += r.verdict.remaining;
  v.flipped = std::max(v.flipped, r.verdict.flipped);
  v.collisions_fell_back = v.collisions_fell_back || r.verdict.collisions_fell_back;
  if (r.verdict.max_violation >= v.max_violation) v.worst = r.verdict.worst;
  v.max_violation = std::max(v.max_violation, r.verdict.max_violation);
  for (const std::string& u : r.verdict.used)
    if (std::find(v.used.begin(), v.used.end(), u) == v.used.end()) v.used.push_back(u);
}

}  // namespace

const Model& Stepper::submodel(const Model& model, int n) {
  std::unique_ptr<Model>& m = submodels_[n];
  if (!m) {
    m = std::make_unique<Model>(model);
    m->dt = model.dt / n;
  }
  return *m;
}

StepReport Stepper::piece(const Model& model, const State& start, int j, int n, State& state) {
  state.step = start.step;  // errors and the last valid configuration name the step, not the substep
  if (n == 1) return attempt(model, state);
  const double s = double(j + 1) / n;
  // pins straight from where they are at the start to where the step takes them; a group the
  // script moved goes rigidly, its pose interpolated (a turned edge keeps its length)
  for (int v = 0; v < model.num_vertices(); ++v)
    if (model.pinned[v]) state.target.row(v) = (1 - s) * start.x.row(v) + s * start.target.row(v);
  for (size_t g = 0; g < model.pins.size() && g < start.pin_scripted.size(); ++g) {
    if (!start.pin_scripted[g]) continue;
    const Pose p = interpolate(start.pin_poses[g], start.pin_target_poses[g], s);
    const PinGroup& group = model.pins[g];
    for (size_t i = 0; i < group.vertices.size(); ++i)
      state.target.row(group.vertices[i]) = p.apply(group.rest.row(i).transpose()).transpose();
    state.pin_scripted[g] = 1;
  }
  // scripted obstacles along the step's motion (the others follow their own paths)
  for (size_t k = 0; k < start.obstacles.size(); ++k)
    if (start.obstacle_scripted[k]) {
      state.obstacle_target[k] = interpolate(start.obstacles[k], start.obstacle_target[k], s);
      state.obstacle_scripted[k] = 1;
    }
  return attempt(submodel(model, n), state);
}

StepReport Stepper::step(const Model& model, State& state) {
  if (collide_) collide_->start_whole_step();
  if (!model.substeps.enabled || model.substeps.max < 2) return attempt(model, state);
  const Stopwatch clock;
  const SubstepPlan plan = plan_substeps(model, state);
  const int max = model.substeps.max;
  const int planned = std::min(plan.n, max);
  const std::string planned_note =
      plan.n > 1 ? std::to_string(planned) + " planned: " + plan.why +
                       (plan.n > max
                            ? "; " + std::to_string(plan.n) + " wanted, capped at substeps.max = " + std::to_string(max)
                            : "")
                 : "";
  const std::string first_try = planned > 1 ? "the " + planned_note : "the full step";
  auto over_budget = [&] { return model.substeps.budget_s > 0 && clock.seconds() >= model.substeps.budget_s; };
  const State start = state;
  // Where a piece of the step (the substep j of n) does not hold (a stage fails, or its verdict
  // breaks a guarantee), it is tried again from its own start as two pieces of half its length,
  // and so on down to dt / max; the pieces that held stand. Before (issue 17), the whole step
  // was tried again in twice as many substeps: the 48 x 48 sheet struck at 30 m/s took 16
  // substeps for one that broke in 8, and could break in another of the 16.
  std::string why;                                      // what the first piece that did not hold broke
  std::optional<StepError> first;                       // how the first piece that failed failed
  int pieces = 0, finest = planned, deepest = planned;  // finest: of the pieces that stand; deepest: tried
  bool split = false, budget_spent = false;
  // A piece of dt / max that did not hold leaves the step degraded whatever the others do: the
  // rest of the step is not split further (a baseline that never holds, narain at tight limits,
  // would otherwise try every piece at every length, 2 max - 1 tries per planned substep).
  bool hopeless = false;
  std::function<StepReport(int, int)> advance = [&](int j, int n) -> StepReport {
    const State before = state;
    deepest = std::max(deepest, n);
    std::optional<StepReport> r;
    std::optional<StepError> err;
    try {
      r = piece(model, start, j, n, state);
    } catch (const StepError& e) {
      err = e;
    }
    if (r && r->verdict.held()) {
      ++pieces;
      finest = std::max(finest, n);
      return std::move(*r);
    }
    if (why.empty()) why = r ? r->verdict.broken() : err->detail;
    if (err && !first) first = err;
    const bool budget = over_budget();
    budget_spent = budget_spent || budget;
    if (2 * n > max || budget || hopeless) {  // nothing finer to try: the piece stands, degraded, or fails
      if (err) throw *err;
      hopeless = hopeless || 2 * n > max;
      ++pieces;
      finest = std::max(finest, n);
      return std::move(*r);
    }
    split = true;
    const State coarse = state;  // what the piece ended with (valid where it did not fail)
    const int pieces_before = pieces, finest_before = finest;
    state = before;
    try {
      StepReport halves = advance(2 * j, 2 * n);
      add_substep(halves, advance(2 * j + 1, 2 * n), false);
      return halves;
    } catch (const StepError&) {
      if (err) throw;
      // the piece finished, if not within its guarantees, where its halves failed: it stands
      state = coarse;
      pieces = pieces_before + 1;
      finest = finest_before;
      return std::move(*r);
    }
  };
  auto finer = [&] {
    return "pieces that did not hold split down to dt / " + std::to_string(deepest) +
           "; substeps.max = " + std::to_string(max) +
           (budget_spent ? ", substeps.budget_s = " + fmt_seconds(model.substeps.budget_s) + " spent" : "");
  };
  StepReport total;
  total.step = start.step;
  try {
    for (int j = 0; j < planned; ++j) add_substep(total, advance(j, planned), j == 0);
  } catch (const StepError& e) {
    if (!split) {  // nothing finer was tried
      if (planned == 1) throw;
      throw StepError(start.step, e.stage, e.detail + " (in the " + planned_note + ")");
    }
    // the first failure says what the user asked for; the finer pieces' only that they failed too
    const StepError& f = first ? *first : e;
    throw StepError(start.step, f.stage,
                    f.detail + " (" + (planned > 1 ? planned_note + "; " : "") + finer() + ": failed too)");
  }
  state.t = start.t + model.dt;  // exactly, not the sum of the pieces
  total.t = state.t;
  const bool held = total.verdict.held();
  // where the limits and the contacts were certified to admit nothing, even in the finest pieces,
  // the step fails cleanly rather than going on outside the limits
  if (!held && !total.collisions.infeasible.empty())
    throw StepError(start.step, "collide",
                    total.collisions.infeasible +
                        " (tried: " + (planned > 1 ? std::to_string(planned) + " planned substeps" : "the full step") +
                        (split ? ", then " + finer() : "; substeps.max = " + std::to_string(max)) + ")");
  std::string note;
  if (!split)
    note = planned > 1 ? planned_note : "";
  else
    note = std::to_string(pieces) + " (" + first_try + ": " + why + "; " + finer() + ")" +
           (held ? "" : "; they did not hold either");
  if (!note.empty()) total.verdict.used.push_back("substeps: " + note);
  total.substeps_planned = planned;
  total.substeps = pieces;
  total.substeps_finest = finest;
  total.discarded = std::max(0.0, clock.seconds() - total.total);
  total.total += total.discarded;
  return total;
}

}  // namespace taut
