#pragma once
// One time step as a fixed list of named stages, each timed (DESIGN.md section 1). The list is
// built once from the model, in the order the stages run; a stage the scene does not use is not
// in it. The stages themselves are in stages.hpp, what lasts between steps in state.hpp.
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/step/model.hpp"
#include "engine/step/report.hpp"
#include "engine/step/stages.hpp"
#include "engine/step/state.hpp"

namespace taut {

class Stepper {
 public:
  explicit Stepper(const Model& model);
  Stepper(const Stepper&) = delete;
  Stepper& operator=(const Stepper&) = delete;

  std::vector<std::string> stage_names() const;
  // Advances `state` by one step, in substeps where the full step does not hold (model.substeps);
  // throws StepError when even the finest substeps fail.
  StepReport step(const Model& model, State& state);

 private:
  // One pass of the stages over model.dt.
  StepReport attempt(const Model& model, State& state);
  // The substep j of n of the step from `start` (from j / n to (j + 1) / n of it), from `state`:
  // a model whose dt is model.dt / n, pins and scripted obstacles interpolated along the step.
  StepReport piece(const Model& model, const State& start, int j, int n, State& state);
  const Model& submodel(const Model& model, int n);
  struct Stage {
    std::string name;
    std::function<void(const Model&, State&, StepContext&, StepReport&)> run;
    // a part of the stage timed on its own and reported before it (collide: detection, "ccd")
    const char* part = nullptr;
    double (*part_seconds)(const StepReport&) = nullptr;
  };
  IntegrateStage integrate_;
  std::optional<StrainStage> strain_;
  std::optional<CollideStage> collide_;
  std::vector<Stage> stages_;
  StepContext ctx_;  // reused from step to step only to keep its buffers
  // the model with dt / n, per n (the stages take dt from the model they are given)
  std::map<int, std::unique_ptr<Model>> submodels_;
};

}  // namespace taut
