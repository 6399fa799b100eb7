#include <algorithm>

#include "engine/step/stages.hpp"

namespace taut {

void CollideStage::run(const Model& model, State& state, StepContext& ctx, StepReport& r) {
  before_ = ctx.candidate;
  handler_.handle(model, ctx.x0, ctx.candidate, state.obstacles, state.obstacle_target, r.collisions);
  if (!r.collisions.error.empty()) throw StepError(state.step, "collide", r.collisions.error);
  for (const Contact& c : handler_.contacts())
    for (const ContactPoint& p : c.p)
      if (p.vertex >= 0) r.collisions.contact_vertices.push_back(p.vertex);
  std::vector<int>& cv = r.collisions.contact_vertices;
  std::sort(cv.begin(), cv.end());
  cv.erase(std::unique(cv.begin(), cv.end()), cv.end());
  // a cloth vertex against an obstacle: a plane row (convex shapes) or a vertex against an
  // obstacle face (meshes); cloth-cloth pairs and edges keep their velocities as they are
  const double dt = model.dt;
  for (const Contact& c : handler_.contacts()) {
    const int v = c.p[0].vertex;
    if (c.obstacle < 0 || v < 0 || model.pinned[size_t(v)]) continue;
    Vec3 obstacle_velocity = Vec3::Zero();
    if (c.kind == Contact::Kind::Plane) {
      // the body point where the vertex started, carried along the obstacle's motion
      const Pose& p0 = state.obstacles[size_t(c.obstacle)];
      const Pose& p1 = state.obstacle_target[size_t(c.obstacle)];
      const Vec3 x0 = ctx.x0.row(v).transpose();
      obstacle_velocity = (p1.apply(p0.R.transpose() * (x0 - p0.t)) - x0) / dt;
    } else if (c.kind == Contact::Kind::VertexFace && c.p[1].vertex < 0 && c.p[2].vertex < 0 && c.p[3].vertex < 0) {
      for (int k = 1; k < 4; ++k)
        obstacle_velocity -= c.w[size_t(k)] * (c.p[size_t(k)].end - c.p[size_t(k)].start) / dt;
    } else {
      continue;
    }
    const double before = c.normal.dot((before_.row(v) - ctx.x0.row(v)).transpose()) / dt;
    ctx.velocity_caps.push_back({v, c.normal, std::max(before, c.normal.dot(obstacle_velocity))});
  }
}

}  // namespace taut
