#include "engine/step/step.hpp"
#include "engine/stop.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cstdio>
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

StepReport Stepper::substepped(const Model& model, const State& start, int n, State& state, bool stop_on_break,
                               bool& partial) {
  partial = false;
  const Model& sub = submodel(model, n);
  state = start;
  StepReport total;
  total.step = start.step;
  for (int k = 1; k <= n; ++k) {
    const double s = double(k) / n;
    // errors and the last valid configuration name the step, not the substep
    state.step = start.step;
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
    for (size_t j = 0; j < start.obstacles.size(); ++j)
      if (start.obstacle_scripted[j]) {
        state.obstacle_target[j] = interpolate(start.obstacles[j], start.obstacle_target[j], s);
        state.obstacle_scripted[j] = 1;
      }
    add_substep(total, attempt(sub, state), k == 1);
    // a try that will be retried finer anyway need not finish once a substep broke a guarantee
    if (stop_on_break && k < n && !total.verdict.held()) {
      partial = true;
      break;
    }
  }
  state.t = start.t + model.dt;  // exactly, not the sum of n substeps
  total.t = state.t;
  total.substeps = n;
  return total;
}

StepReport Stepper::step(const Model& model, State& state) {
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
  auto ladder = [&](int n, bool budget) {
    return (n == planned ? std::string("no finer try")
                         : std::to_string(2 * planned) + " to " + std::to_string(n) + " substeps failed too") +
           "; substeps.max = " + std::to_string(max) +
           (budget ? ", substeps.budget_s = " + fmt_seconds(model.substeps.budget_s) + " spent" : "");
  };
  const State start = state;
  std::string why;                                       // why the first try did not hold
  std::optional<StepError> first;                        // how it failed, if it did
  std::optional<std::pair<StepReport, State>> degraded;  // or what it ended with, if it did not fail
  // The step as it stands: where the limits and the contacts were certified to admit nothing, even
  // in the finest substeps, it fails cleanly rather than going on outside the limits.
  auto settle = [&](StepReport r, int n, const std::string& note, int finest) {
    if (!r.verdict.held() && !r.collisions.infeasible.empty())
      throw StepError(
          start.step, "collide",
          r.collisions.infeasible +
              " (tried: " + (planned > 1 ? std::to_string(planned) + " planned substeps" : "the full step") +
              (finest == planned
                   ? ""
                   : ", then " + std::to_string(2 * planned) + " to " + std::to_string(finest) + " substeps") +
              "; substeps.max = " + std::to_string(max) + ")");
    if (!note.empty()) r.verdict.used.push_back("substeps: " + note);
    r.substeps_planned = planned;
    r.substeps = n;
    r.discarded = std::max(0.0, clock.seconds() - r.total);
    r.total += r.discarded;
    return r;
  };
  for (int n = planned;; n *= 2) {
    const bool is_first = n == planned;
    const bool last_by_count = 2 * n > max;
    try {
      bool partial = false;
      StepReport r =
          n == 1 ? attempt(model, state) : substepped(model, start, n, state, !is_first && !last_by_count, partial);
      const bool budget = !last_by_count && over_budget();
      if (r.verdict.held())
        return settle(std::move(r), n,
                      is_first ? (n > 1 ? planned_note : "") : std::to_string(n) + " (" + first_try + ": " + why + ")",
                      n);
      if (is_first) why = r.verdict.broken();
      if ((last_by_count || budget) && !partial)  // nothing finer to try: this try stands, degraded
        return settle(std::move(r), n,
                      is_first ? planned_note
                               : std::to_string(n) + " (" + first_try + ": " + why + "); they did not hold either" +
                                     (budget ? "; substeps.budget_s spent" : ""),
                      n);
      if (is_first) {
        degraded.emplace(std::move(r), state);
      } else if (budget) {  // the budget ran out in a try that stopped early: the first try stands
        state = std::move(degraded->second);
        return settle(std::move(degraded->first), planned,
                      (planned > 1 ? planned_note + "; " : "") + "a finer try ran out of substeps.budget_s", n);
      }
    } catch (const StepError& e) {
      const bool budget = !last_by_count && over_budget();
      if (is_first) {
        why = e.detail;
        first = e;
      }
      if (!last_by_count && !budget) continue;
      if (is_first) {  // nothing finer to try
        if (planned == 1) throw;
        throw StepError(start.step, e.stage, e.detail + " (in the " + planned_note + ")");
      }
      if (degraded) {  // the first try finished, if not within its guarantees: it stands, degraded
        state = std::move(degraded->second);
        return settle(std::move(degraded->first), planned,
                      (planned > 1 ? planned_note + "; " : "") + ladder(n, budget) + " (" + e.detail + ")", n);
      }
      // the first try's failure says what the user asked for; the substeps' only that they failed too
      throw StepError(start.step, first->stage,
                      first->detail + " (" + (planned > 1 ? planned_note + "; " : "") + ladder(n, budget) + ")");
    }
  }
}

}  // namespace taut
