#include "engine/step/step.hpp"

#include <chrono>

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

StepReport Stepper::step(const Model& model, State& state) {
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

}  // namespace taut
