#include "engine/step/step.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <optional>

namespace taut {

Stepper::Stepper(const Model& model) : integrate_(model) {
  if (StrainStage::needed(model)) strain_.emplace(model);
  if (CollideStage::needed(model)) collide_.emplace(model);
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
  NewtonReport& n = total.newton;
  n.iterations += r.newton.iterations;
  n.converged = n.converged && r.newton.converged;
  n.stationary = n.stationary || r.newton.stationary;
  n.capped = n.capped || r.newton.capped;
  n.update = r.newton.update;
  n.objective = r.newton.objective;
  n.line_search_cuts += r.newton.line_search_cuts;
  LimitReport& l = total.limiting;
  if (int(r.limiting.status) > int(l.status)) {
    l.status = r.limiting.status;
    l.message = r.limiting.message;
  }
  l.iterations += r.limiting.iterations;
  l.rounds += r.limiting.rounds;
  l.zones += r.limiting.zones;
  l.rescued += r.limiting.rescued;
  l.max_violation = std::max(l.max_violation, r.limiting.max_violation);
  l.flipped = std::max(l.flipped, r.limiting.flipped);
  l.objective += r.limiting.objective;
  if (!r.limiting.trace.empty()) l.trace = r.limiting.trace;
  CollisionReport& c = total.collisions;
  c.detected += r.collisions.detected;
  c.iterations += r.collisions.iterations;
  c.remaining += r.collisions.remaining;
  c.zones += r.collisions.zones;
  c.failsafe = c.failsafe || r.collisions.failsafe;
  c.failsafe_zones = std::max(c.failsafe_zones, r.collisions.failsafe_zones);
  c.solver_iterations += r.collisions.solver_iterations;
  c.rescued += r.collisions.rescued;
  c.ccd_s += r.collisions.ccd_s;
  c.response_s += r.collisions.response_s;
  if (!r.collisions.message.empty()) c.message = r.collisions.message;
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

StepReport Stepper::substepped(const Model& model, const State& start, int n, State& state) {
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
  }
  state.t = start.t + model.dt;  // exactly, not the sum of n substeps
  total.t = state.t;
  total.substeps = n;
  return total;
}

StepReport Stepper::step(const Model& model, State& state) {
  if (!model.substeps.enabled || model.substeps.max < 2) return attempt(model, state);
  const State start = state;
  std::string why;                 // why the full step did not hold
  std::optional<StepError> first;  // how it failed, if it did
  std::optional<std::pair<StepReport, State>> degraded;  // or what it ended with, if it did not fail
  try {
    StepReport r = attempt(model, state);
    if (r.verdict.held()) return r;
    why = r.verdict.broken();
    degraded.emplace(std::move(r), state);
  } catch (const StepError& e) {
    why = e.detail;
    first = e;
  }
  for (int n = 2;; n *= 2) {
    const bool finest = 2 * n > model.substeps.max;
    try {
      StepReport r = substepped(model, start, n, state);
      if (r.verdict.held() || finest) {
        r.verdict.used.push_back("substeps: " + std::to_string(n) + " (the full step: " + why + ")" +
                                 (r.verdict.held() ? "" : "; they did not hold either"));
        return r;
      }
    } catch (const StepError& e) {
      if (!finest) continue;
      const std::string tried = "2 to " + std::to_string(n) + " substeps failed too; substeps.max = " +
                                std::to_string(model.substeps.max);
      if (degraded) {  // the full step finished, if not within its guarantees: it stands, degraded
        state = std::move(degraded->second);
        degraded->first.verdict.used.push_back("substeps: " + tried + " (" + e.detail + ")");
        return std::move(degraded->first);
      }
      // the full step's failure says what the user asked for; the substeps' only that they failed too
      throw StepError(start.step, first->stage, first->detail + " (" + tried + ")");
    }
  }
}

}  // namespace taut
