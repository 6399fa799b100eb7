#include "app/simulation.hpp"

namespace taut {

Simulation::Simulation(LoadedScene loaded)
    : loaded_(std::move(loaded)),
      model_(std::make_unique<Model>(build_model(loaded_.scene.sim))),
      stepper_(std::make_unique<Stepper>(*model_)),
      state_(initial_state(*model_)) {}

StepReport Simulation::advance() {
  if (loaded_.script->has_on_step()) loaded_.script->on_step(state_.t + model_->dt, state_.step).apply(*model_, state_);
  return stepper_->step(*model_, state_);
}

void Simulation::run(int steps, const std::function<void(const StepReport&)>& after_step) {
  while (state_.step < steps) after_step(advance());
}

void Simulation::rebuild(const SimDef& def) {
  auto model = std::make_unique<Model>(build_model(def));  // throws before anything changed
  auto stepper = std::make_unique<Stepper>(*model);
  stepper_ = std::move(stepper);  // the old stepper goes before the model it refers to
  model_ = std::move(model);
  // the last configuration within the limits stays a valid reference unless the limits changed
  bool same_limits = def.materials.size() == loaded_.scene.sim.materials.size();
  for (size_t m = 0; same_limits && m < def.materials.size(); ++m)
    same_limits = def.materials[m].strain_limits == loaded_.scene.sim.materials[m].strain_limits &&
                  def.materials[m].anisotropic == loaded_.scene.sim.materials[m].anisotropic;
  if (!same_limits) state_.last_valid = {};
  loaded_.scene.sim = def;
}

}  // namespace taut
