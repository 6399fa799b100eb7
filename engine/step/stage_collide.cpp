#include <algorithm>

#include "engine/measure/strain.hpp"
#include "engine/registry.hpp"
#include "engine/step/format.hpp"
#include "engine/step/stages.hpp"
#include "engine/step/verdict.hpp"
#include "engine/timer.hpp"

namespace taut {

namespace {

// The candidate's strain and inversion as the verdict measures them (verdict.hpp), so that an
// alternation stops exactly where the step would hold.
StepVerdict strain_verdict(const Model& model, const StepContext& ctx) {
  std::vector<ElementStrain> tris, tets;
  StrainStats stats;
  measure_strain(model, ctx.candidate, ctx.ref_normals, tris, tets, stats);
  return check_strain(model, tris, tets);
}

}  // namespace

CollideStage::CollideStage(const Model& model, StrainStage* strain)
    : handler_(model), strain_(find_response(model.collisions->response)->alternates_with_strain ? strain : nullptr) {}

void CollideStage::run(const Model& model, State& state, StepContext& ctx, StepReport& r) {
  before_ = ctx.candidate;
  CollisionReport& c = r.collisions;
  handler_.handle(model, ctx.x0, ctx.candidate, state.obstacles, state.obstacle_target, c);
  if (!c.error.empty()) throw StepError(state.step, "collide", c.error);
  std::vector<Contact> contacts = handler_.contacts();
  // iiz+sl: the strain stage, then detection and the response again, while the collision-free
  // positions break the limits; each pass starts from the last one's positions, as ARCSim's
  // stages follow each other. The last pass is always the response's, so no contact is left
  // wherever it can clear them; the limits may stay broken (the verdict measures and says so).
  if (strain_) {
    for (;;) {
      const StepVerdict v = strain_verdict(model, ctx);
      if (v.strain && v.inversion) break;
      if (c.alternations >= model.collisions->alternations) {
        c.message = "iiz+sl: the strain limits still broken after " + std::to_string(c.alternations) +
                    " alternation(s) (collisions.alternations; max violation " + format_g(v.max_violation) + ", " +
                    std::to_string(v.flipped) + " element(s) turned over)";
        break;
      }
      const Stopwatch clock;
      const double energy_change = r.limiting.energy_change;
      try {
        strain_->run(model, state, ctx, r);
      } catch (const StepError& e) {
        throw StepError(state.step, "collide",
                        "iiz+sl alternation " + std::to_string(c.alternations + 1) + ", strain stage: " + e.detail);
      }
      r.limiting.energy_change += energy_change;
      CollisionReport pass;
      handler_.handle(model, ctx.x0, ctx.candidate, state.obstacles, state.obstacle_target, pass);
      pass.alternations = 1;
      pass.strain_s = clock.seconds() - pass.ccd_s - pass.response_s - pass.trace_s;
      pass.response_s += pass.strain_s;
      for (CollisionPass& d : pass.passes) d.t_s += pass.strain_s;  // the strain pass came first
      accumulate(c, pass);
      if (!c.error.empty()) throw StepError(state.step, "collide", c.error);
      contacts.insert(contacts.end(), handler_.contacts().begin(), handler_.contacts().end());
    }
  }
  for (const Contact& k : contacts)
    for (const ContactPoint& p : k.p)
      if (p.vertex >= 0) c.contact_vertices.push_back(p.vertex);
  std::vector<int>& cv = c.contact_vertices;
  std::sort(cv.begin(), cv.end());
  cv.erase(std::unique(cv.begin(), cv.end()), cv.end());
  // a cloth vertex against an obstacle: a plane row (convex shapes) or a vertex against an
  // obstacle face (meshes); cloth-cloth pairs and edges keep their velocities as they are
  const double dt = model.dt;
  for (const Contact& k : contacts) {
    const int v = k.p[0].vertex;
    if (k.obstacle < 0 || v < 0 || model.pinned[size_t(v)]) continue;
    Vec3 obstacle_velocity = Vec3::Zero();
    if (k.kind == Contact::Kind::Plane) {
      // the body point where the vertex started, carried along the obstacle's motion
      const Pose& p0 = state.obstacles[size_t(k.obstacle)];
      const Pose& p1 = state.obstacle_target[size_t(k.obstacle)];
      const Vec3 x0 = ctx.x0.row(v).transpose();
      obstacle_velocity = (p1.apply(p0.R.transpose() * (x0 - p0.t)) - x0) / dt;
    } else if (k.kind == Contact::Kind::VertexFace && k.p[1].vertex < 0 && k.p[2].vertex < 0 && k.p[3].vertex < 0) {
      for (int j = 1; j < 4; ++j)
        obstacle_velocity -= k.w[size_t(j)] * (k.p[size_t(j)].end - k.p[size_t(j)].start) / dt;
    } else {
      continue;
    }
    const double before = k.normal.dot((before_.row(v) - ctx.x0.row(v)).transpose()) / dt;
    ctx.velocity_caps.push_back({v, k.normal, std::max(before, k.normal.dot(obstacle_velocity))});
  }
}

}  // namespace taut
