#include "engine/step/stages.hpp"

namespace taut {

void IntegrateStage::run(const Model& model, State& state, StepContext& ctx, StepReport& r) {
  ctx.x0 = state.x;
  ctx.velocity_caps.clear();
  // obstacles the scene's on_step did not move follow their own motion
  for (size_t k = 0; k < model.obstacles.size(); ++k)
    if (!state.obstacle_scripted[k]) state.obstacle_target[k] = obstacle_pose(model.obstacles[k], state.t + model.dt);
  ctx.ref_normals = triangle_normals(model, state.x);
  r.newton = integrator_.solve(model, state.x, state.v, state.target, ctx.candidate);
  if (!r.newton.failure.empty()) throw StepError(state.step, "integrate", r.newton.failure);
}

}  // namespace taut
