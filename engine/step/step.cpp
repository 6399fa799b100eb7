#include "engine/step/step.hpp"

#include <Eigen/Geometry>
#include <chrono>

#include "engine/projection/strain.hpp"
#include "engine/solvers/local.hpp"

namespace taut {

State initial_state(const Model& model) {
  State s;
  s.x = model.X;
  s.v = Points::Zero(model.num_vertices(), 3);
  s.target = model.X;
  for (const auto& o : model.obstacles) s.obstacles.push_back(o.pose0);
  s.obstacle_target = s.obstacles;
  s.obstacle_scripted.assign(model.obstacles.size(), 0);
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

void set_obstacle_transform(const Model& model, State& state, int obstacle, const PinTransform& tf) {
  const ObstacleInfo& o = model.obstacles.at(obstacle);
  const Mat3 R = Eigen::AngleAxisd(tf.angle, tf.axis.normalized()).toRotationMatrix();
  Pose& p = state.obstacle_target.at(obstacle);
  p.R = R * o.pose0.R;
  p.t = tf.center + R * (o.pose0.t - tf.center) + tf.translate;
  state.obstacle_scripted.at(obstacle) = 1;
}

Stepper::Stepper(const Model& model) : integrator_(model) {
  stages_.push_back({"integrate", [this](const Model& m, State& s, StepReport& r) {
                       x0_ = s.x;
                       // obstacles the scene's on_step did not move follow their own motion
                       for (size_t k = 0; k < m.obstacles.size(); ++k)
                         if (!s.obstacle_scripted[k]) s.obstacle_target[k] = obstacle_pose(m.obstacles[k], s.t + m.dt);
                       ref_normals_ = triangle_normals(m, s.x);
                       r.newton = integrator_.solve(m, s.x, s.v, s.target, candidate_);
                       if (!r.newton.failure.empty()) throw StepError(s.step, "integrate", r.newton.failure);
                     }});
  // later stages go here, each only when the model has them
  for (size_t m = 0; m < model.meshes.size(); ++m) {
    const MaterialDef& mat = model.materials[model.meshes[m].material];
    if (!mat.strain_limits || !mat.limiting.enabled) continue;
    Limiter l;
    l.mesh = int(m);
    l.settings.tolerance = mat.limiting.tolerance;
    l.settings.max_iterations = mat.limiting.max_iterations;
    l.settings.max_rounds = mat.limiting.max_rounds;
    l.solver = make_solver(mat.limiting.solver, l.settings);
    limiters_.push_back(std::move(l));
  }
  if (!limiters_.empty())
    stages_.push_back({"strain", [this](const Model& m, State& s, StepReport& r) { limit_strain(m, s, r.limiting); }});
  if (model.collisions) {
    collider_ = std::make_unique<CollisionHandler>(model);
    stages_.push_back({"collide", [this](const Model& m, State& s, StepReport& r) {
                         collider_->handle(m, x0_, candidate_, s.obstacles, s.obstacle_target, r.collisions);
                         if (!r.collisions.error.empty()) throw StepError(s.step, "collide", r.collisions.error);
                       }});
  }
  stages_.push_back({"finish", [this](const Model& m, State& s, StepReport&) {
                       if (!candidate_.allFinite()) throw StepError(s.step, "finish", "positions are not finite");
                       s.v = (candidate_ - x0_) / m.dt;
                       s.x = candidate_;
                       s.obstacles = s.obstacle_target;
                       std::fill(s.obstacle_scripted.begin(), s.obstacle_scripted.end(), 0);
                       s.t += m.dt;
                       s.step += 1;
                     }});
  stages_.push_back({"measure", [this](const Model& m, State& s, StepReport& r) {
                       measure_strain(m, s.x, ref_normals_, tri_strain_, tet_strain_, r.strain);
                       if (r.strain.max_violation.value_or(0.0) <= kValidViolation && r.strain.flipped == 0) {
                         valid_ = s.x;
                         valid_step_ = s.step;
                       }
                     }});
}

void Stepper::limit_strain(const Model& model, State& state, LimitReport& r) {
  r.active = true;
  for (auto& l : limiters_) {
    const MeshInfo& mi = model.meshes[l.mesh];
    const StrainLimitingDef& def = model.materials[mi.material].limiting;
    // A step that starts outside the limits or with triangles turned over (after a collision
    // projection that had to leave the strain constraints out) takes its reference, the normals
    // that say which triangles are flipped and the fallback frames, from the last configuration
    // that met the limits, if that is recent. With static pins that configuration is feasible
    // for its own frames, where the frames of a start that breaks the limits may admit nothing,
    // and a triangle the collision projection turned over is turned back.
    const bool recent =
        valid_.rows() == x0_.rows() && state.step >= valid_step_ && state.step - valid_step_ <= kValidSteps;
    ProjectionProblem p = strain_problem(model, l.mesh, recent ? valid_ : x0_, candidate_, def.aux_mass);
    Points x;
    SolveReport sr;
    int zones = 0;
    if (def.mode == StrainMode::Local)
      sr = project_local(p, *l.solver, l.settings, LocalSettings{}, x, &zones);
    else
      sr = project(p, *l.solver, l.settings, x);
    // ipm and sdpa must meet the limits; narain is the baseline that may not, and says so
    const bool must_meet = l.solver->uses_frames();
    if (sr.status != SolveStatus::Optimal && must_meet) {
      std::string msg = "mesh '" + mi.name + "': " + l.solver->name() + " " + to_string(sr.status) + ": " + sr.message;
      if (!sr.offending.empty()) {
        msg += " (elements";
        for (size_t i = 0; i < std::min<size_t>(sr.offending.size(), 8); ++i) {
          msg += ' ';
          msg += std::to_string(p.elements[sr.offending[i]].source);
        }
        msg += sr.offending.size() > 8 ? " ...)" : ")";
      }
      throw StepError(state.step, "strain", msg);
    }
    if (!x.topRows(mi.num_vertices).allFinite())
      throw StepError(state.step, "strain", "mesh '" + mi.name + "': positions are not finite");
    candidate_.middleRows(mi.first_vertex, mi.num_vertices) = x.topRows(mi.num_vertices);
    r.solver = l.solver->name();
    r.mode = def.mode == StrainMode::Local ? "local" : "global";
    if (int(sr.status) > int(r.status)) {
      r.status = sr.status;
      r.message = sr.message;
    }
    r.iterations += sr.iterations;
    r.rounds += sr.rounds;
    r.zones += zones;
    r.max_violation = std::max(r.max_violation, sr.max_violation);
    r.flipped += sr.flipped;
    r.objective += sr.objective;
    r.trace = std::move(sr.trace);
  }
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
    const double secs = std::chrono::duration<double>(clock::now() - t0).count();
    if (stage.name == "collide") {  // detection and response apart (report.json wall_s.ccd, wall_s.collide)
      r.wall.push_back({"ccd", r.collisions.ccd_s});
      r.wall.push_back({"collide", secs - r.collisions.ccd_s});
    } else {
      r.wall.push_back({stage.name, secs});
    }
  }
  r.total = std::chrono::duration<double>(clock::now() - start).count();
  r.t = state.t;
  return r;
}

}  // namespace taut
