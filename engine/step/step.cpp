#include "engine/step/step.hpp"

#include <Eigen/Geometry>
#include <chrono>

namespace taut {

State initial_state(const Model& model) {
  State s;
  s.x = model.X;
  s.v = Points::Zero(model.num_vertices(), 3);
  s.target = model.X;
  return s;
}

void set_pin_transform(const Model& model, State& state, int group, const PinTransform& tf) {
  const PinGroup& g = model.pins.at(group);
  const Mat3 R = Eigen::AngleAxisd(tf.angle, tf.axis.normalized()).toRotationMatrix();
  for (size_t i = 0; i < g.vertices.size(); ++i) {
    const Vec3 p = g.rest.row(i).transpose();
    state.target.row(g.vertices[i]) = (tf.center + R * (p - tf.center) + tf.translate).transpose();
  }
}

Stepper::Stepper(const Model& model) : integrator_(model) {
  stages_.push_back({"integrate", [this](const Model& m, State& s, StepReport& r) {
                       x0_ = s.x;
                       ref_normals_ = triangle_normals(m, s.x);
                       r.newton = integrator_.solve(m, s.x, s.v, s.target, candidate_);
                       if (!r.newton.failure.empty()) throw StepError(s.step, "integrate", r.newton.failure);
                     }});
  // later stages (strain limiting, collisions) go here, each only when the model has them
  stages_.push_back({"finish", [this](const Model& m, State& s, StepReport&) {
                       if (!candidate_.allFinite()) throw StepError(s.step, "finish", "positions are not finite");
                       s.v = (candidate_ - x0_) / m.dt;
                       s.x = candidate_;
                       s.t += m.dt;
                       s.step += 1;
                     }});
  stages_.push_back({"measure", [this](const Model& m, State& s, StepReport& r) {
                       measure_strain(m, s.x, ref_normals_, tri_strain_, tet_strain_, r.strain);
                     }});
}

std::vector<std::string> Stepper::stage_names() const {
  std::vector<std::string> names;
  for (const auto& s : stages_) names.push_back(s.name);
  return names;
}

void Stepper::measure(const Model& model, const State& state, StrainStats& stats) {
  measure_strain(model, state.x, triangle_normals(model, state.x), tri_strain_, tet_strain_, stats);
}

StepReport Stepper::step(const Model& model, State& state) {
  using clock = std::chrono::steady_clock;
  StepReport r;
  r.step = state.step;
  const auto start = clock::now();
  for (const auto& stage : stages_) {
    const auto t0 = clock::now();
    stage.run(model, state, r);
    r.wall.push_back({stage.name, std::chrono::duration<double>(clock::now() - t0).count()});
  }
  r.total = std::chrono::duration<double>(clock::now() - start).count();
  r.t = state.t;
  return r;
}

}  // namespace taut
