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
  // The step from `start` as n substeps of a model whose dt is model.dt / n. With stop_on_break it
  // stops at the first substep that breaks a guarantee and sets `partial` (state is then mid-step).
  StepReport substepped(const Model& model, const State& start, int n, State& state, bool stop_on_break,
                        bool& partial);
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
