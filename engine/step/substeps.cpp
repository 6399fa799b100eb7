#include "engine/step/substeps.hpp"
#include "engine/step/format.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "engine/collision/bvh.hpp"

namespace taut {

namespace {

// The furthest any point of the obstacle moves from p0 to p1: its origin's travel plus what the
// turn moves a point at the bound radius (|R1 - R0| is 2 sin(angle / 2) for a rotation).
double travel(const ObstacleInfo& o, const Pose& p0, const Pose& p1) {
  const double c = std::clamp(((p0.R.transpose() * p1.R).trace() - 1) / 2, -1.0, 1.0);
  return (p1.t - p0.t).norm() + 2 * std::sin(std::acos(c) / 2) * o.bound_radius;
}

}  // namespace

SubstepPlan plan_substeps(const Model& model, const State& state) {
  SubstepPlan plan;
  if (!model.collisions || model.obstacles.empty() || model.substeps.obstacle_travel <= 0) return plan;
  const double margin = model.collisions->thickness;
  for (size_t k = 0; k < model.obstacles.size(); ++k) {
    const ObstacleInfo& o = model.obstacles[k];
    const Pose& p0 = state.obstacles[k];
    const Pose p1 = state.obstacle_scripted[k] ? state.obstacle_target[k] : obstacle_pose(o, state.t + model.dt);
    const double moved = travel(o, p0, p1);
    if (moved <= 0) continue;
    // the obstacle's swept volume lies within the bound sphere around its origin's path
    Aabb swept;
    for (const Vec3& c : {p0.t, p1.t}) {
      grow(swept, c - Vec3::Constant(o.bound_radius + margin));
      grow(swept, c + Vec3::Constant(o.bound_radius + margin));
    }
    // the surface triangles whose motion over the step, as it started, may reach it
    double shortest = std::numeric_limits<double>::infinity();
    for (const MeshInfo& m : model.meshes)
      for (int f = 0; f < int(m.surface.rows()); ++f) {
        Aabb b;
        for (int i = 0; i < 3; ++i) {
          const int v = m.surface(f, i);
          const Vec3 x = state.x.row(v).transpose();
          grow(b, x);
          grow(b, x + model.dt * state.v.row(v).transpose());
        }
        if (!overlap(b, swept)) continue;
        for (int i = 0; i < 3; ++i)
          shortest = std::min(shortest, (state.x.row(m.surface(f, i)) - state.x.row(m.surface(f, (i + 1) % 3))).norm());
      }
    if (!std::isfinite(shortest) || shortest <= 0) continue;
    const double per_substep = model.substeps.obstacle_travel * shortest;
    const double need = std::ceil(moved / per_substep - 1e-9);
    const int n = need >= 1024 ? 1024 : std::max(1, int(need));
    if (n > plan.n) {
      plan.n = n;
      plan.why = "obstacle '" + o.name + "' moves " + format_g(moved) +
                 " m in the step; the elements it may touch have edges of " + format_g(shortest) +
                 " m (substeps.obstacle_travel = " + format_g(model.substeps.obstacle_travel) + ")";
    }
  }
  return plan;
}

}  // namespace taut
