#include "engine/step/stages.hpp"

namespace taut {

void CollideStage::run(const Model& model, State& state, StepContext& ctx, StepReport& r) {
  handler_.handle(model, ctx.x0, ctx.candidate, state.obstacles, state.obstacle_target, r.collisions);
  if (!r.collisions.error.empty()) throw StepError(state.step, "collide", r.collisions.error);
}

}  // namespace taut
