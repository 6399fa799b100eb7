#pragma once
// A scene in motion: the loaded scene, the model built from it, the state and the stepper. The
// app's one run loop: `run` (and `snapshot` through it), `repl` and `bench collision` step every
// scene through this class, so the scene's on_step and the step are called in one place.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/step/step.hpp"
#include "scripting/scene.hpp"

namespace taut {

class Simulation {
 public:
  // Builds the model from the scene as loaded (or adjusted since); throws DefinitionError.
  explicit Simulation(LoadedScene loaded);

  Scene& scene() { return loaded_.scene; }
  const Scene& scene() const { return loaded_.scene; }
  const Model& model() const { return *model_; }
  State& state() { return state_; }
  const State& state() const { return state_; }
  std::vector<std::string> stage_names() const { return stepper_->stage_names(); }

  // The scene's on_step for the next step (it moves pins and obstacles), then the step. Throws
  // SceneError (the script) or StepError (the step); the state is then partly advanced.
  StepReport advance();
  // Advances until state().step reaches `steps`, calling after_step with each step's report.
  void run(int steps, const std::function<void(const StepReport&)>& after_step);

  // A changed definition (the repl's set()): a new model and stepper, the same state (less its
  // last configuration within the limits when the limits changed). Throws DefinitionError
  // before anything changed.
  void rebuild(const SimDef& def);

 private:
  LoadedScene loaded_;
  std::unique_ptr<Model> model_;
  std::unique_ptr<Stepper> stepper_;  // refers to *model_
  State state_;
};

}  // namespace taut
