#include <algorithm>

#include "engine/step/stages.hpp"

namespace taut {

void finish_stage(const Model& model, State& state, StepContext& ctx, StepReport&) {
  if (!ctx.candidate.allFinite()) throw StepError(state.step, "finish", "positions are not finite");
  state.v = (ctx.candidate - ctx.x0) / model.dt;
  for (const VelocityCap& c : ctx.velocity_caps) {
    const double vn = c.normal.dot(state.v.row(c.vertex).transpose());
    if (vn > c.cap) state.v.row(c.vertex) -= (vn - c.cap) * c.normal.transpose();
  }
  ctx.velocity_caps.clear();
  state.x = ctx.candidate;
  state.obstacles = state.obstacle_target;
  std::fill(state.obstacle_scripted.begin(), state.obstacle_scripted.end(), 0);
  for (size_t g = 0; g < state.pin_scripted.size(); ++g)
    if (state.pin_scripted[g]) state.pin_poses[g] = state.pin_target_poses[g];
  std::fill(state.pin_scripted.begin(), state.pin_scripted.end(), 0);
  state.t += model.dt;
  state.step += 1;
}

}  // namespace taut
