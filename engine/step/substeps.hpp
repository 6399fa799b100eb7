#pragma once
// How many substeps a step needs before it starts (issue 17): an obstacle whose swept volume over
// the step reaches the cloth gets as many as keep every point of it from moving further than
// SubstepSettings::obstacle_travel times the shortest edge of the elements it may touch, per
// substep. A contact is linearised at the start of its substep, so an obstacle that crosses
// several elements in one substep meets a cloth whose constraints no longer describe it.
#include <string>

#include "engine/step/model.hpp"
#include "engine/step/state.hpp"

namespace taut {

struct SubstepPlan {
  int n = 1;            // substeps the step starts with (1: the full step), before the cap
  std::string why;      // which obstacle asked for them and why (empty when n == 1)
};

// The plan for the step from `state` (its obstacles' poses at the start, and at the end where the
// scene scripted them; else their own motion).
SubstepPlan plan_substeps(const Model& model, const State& state);

}  // namespace taut
