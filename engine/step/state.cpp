#include "engine/step/state.hpp"

#include <Eigen/Geometry>

namespace taut {

State initial_state(const Model& model) {
  State s;
  s.x = model.X;
  s.v = Points::Zero(model.num_vertices(), 3);
  s.target = model.X;
  for (const auto& o : model.obstacles) s.obstacles.push_back(o.pose0);
  s.obstacle_target = s.obstacles;
  s.obstacle_scripted.assign(model.obstacles.size(), 0);
  s.pin_poses.assign(model.pins.size(), Pose{});
  s.pin_target_poses = s.pin_poses;
  s.pin_scripted.assign(model.pins.size(), 0);
  return s;
}

void set_pin_transform(const Model& model, State& state, int group, const PinTransform& tf) {
  const PinGroup& g = model.pins.at(group);
  const Mat3 R = Eigen::AngleAxisd(tf.angle, tf.axis.normalized()).toRotationMatrix();
  for (size_t i = 0; i < g.vertices.size(); ++i) {
    const Vec3 p = g.rest.row(i).transpose();
    state.target.row(g.vertices[i]) = (tf.center + R * (p - tf.center) + tf.translate).transpose();
  }
  if (state.pin_target_poses.size() == model.pins.size()) {
    state.pin_target_poses[size_t(group)] = {R, tf.center + tf.translate - R * tf.center};
    state.pin_scripted[size_t(group)] = 1;
  }
}

void set_obstacle_transform(const Model& model, State& state, int obstacle, const PinTransform& tf) {
  const ObstacleInfo& o = model.obstacles.at(obstacle);
  const Mat3 R = Eigen::AngleAxisd(tf.angle, tf.axis.normalized()).toRotationMatrix();
  Pose& p = state.obstacle_target.at(obstacle);
  p.R = R * o.pose0.R;
  p.t = tf.center + R * (o.pose0.t - tf.center) + tf.translate;
  state.obstacle_scripted.at(obstacle) = 1;
}

void measure_state(const Model& model, State& state, StrainStats& stats) {
  measure_strain(model, state.x, triangle_normals(model, state.x), state.tri_strain, state.tet_strain, stats);
}

double mechanical_energy(const Model& model, const State& state) { return mechanical_energy(model, state.x, state.v); }

double mechanical_energy(const Model& model, const Points& x, const Points& vel) {
  double e = 0;
  for (int v = 0; v < model.num_vertices(); ++v) {
    e += 0.5 * model.mass[v] * vel.row(v).squaredNorm();
    e -= model.mass[v] * model.gravity.dot((x.row(v) - model.X.row(v)).transpose());
  }
  for (const TriElement& el : model.tris) {
    const Vec3 q[3] = {x.row(el.v[0]), x.row(el.v[1]), x.row(el.v[2])};
    e += membrane_energy(q, el.rest, model.membrane[el.material], nullptr, nullptr);
  }
  for (const TetElement& el : model.tets) {
    const Vec3 q[4] = {x.row(el.v[0]), x.row(el.v[1]), x.row(el.v[2]), x.row(el.v[3])};
    e += tet_energy(q, el.rest, model.elastic[el.material], nullptr, nullptr);
  }
  for (const Hinge& h : model.hinges) {
    const Vec3 q[4] = {x.row(h.v[0]), x.row(h.v[1]), x.row(h.v[2]), x.row(h.v[3])};
    e += hinge_energy(h, q, nullptr, nullptr);
  }
  return e;
}

}  // namespace taut
