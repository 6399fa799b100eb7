// Collision response end to end: cloth on obstacles and on itself, sdp, iiz and iiz+sl, the
// threshold rule for pairs that start close, sdp's levels and iiz+sl's alternations.
#include <catch2/catch.hpp>
#include <cmath>

#include "bench/fixtures.hpp"
#include "engine/collision/detect.hpp"
#include "engine/registry.hpp"
#include "engine/step/step.hpp"

using namespace taut;

namespace {

// A square cloth above an obstacle or another cloth, falling under gravity.
SimDef falling_cloth(int n, double y) {
  SheetSpec spec;
  spec.cells = {n, n};
  spec.plane = Plane::XZ;
  spec.center = {0, y, 0};
  spec.limits = std::array<double, 2>{0.9, 1.1};
  SimDef def = sheet_def(spec);
  def.dt = 1.0 / 100;
  def.steps = 40;
  def.materials[0].cloth.stretch = 200;
  def.materials[0].limiting.mode = StrainMode::Local;
  CollisionDef c;
  c.thickness = 2e-3;
  def.collisions = c;
  return def;
}

ObstacleDef ball_obstacle(double radius) {
  ObstacleDef ball;
  ball.name = "ball";
  ball.shape.kind = ShapeKind::Sphere;
  ball.shape.radius = radius;
  return ball;
}

struct RunResult {
  int steps_with_contacts = 0;
  int max_remaining = 0;
  int max_flipped = 0;
  double min_y = 1e9;
  double iterations = 0;
};

RunResult run(const SimDef& def, int steps) {
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  RunResult out;
  for (int i = 0; i < steps; ++i) {
    const StepReport r = stepper.step(model, s);
    REQUIRE(r.collisions.active);
    out.steps_with_contacts += r.collisions.detected > 0;
    out.iterations += r.collisions.iterations;
    out.max_remaining = std::max(out.max_remaining, r.collisions.remaining);
    out.max_flipped = std::max(out.max_flipped, r.strain.flipped);
    out.min_y = std::min(out.min_y, s.x.col(1).minCoeff());
  }
  return out;
}

// Nothing turned over at x and the limits held to the solver's tolerance (1e-6: ipm's answers
// meet them to about 1e-8, so this is the tolerance with a margin, not a loosened bound).
void check_strain_held(const Model& model, const Points& x0, const Points& x) {
  std::vector<ElementStrain> tris, tets;
  StrainStats stats;
  measure_strain(model, x, triangle_normals(model, x0), tris, tets, stats);
  CHECK(stats.flipped == 0);
  CHECK(*stats.max_violation <= 1e-6);
}

}  // namespace

TEST_CASE("cloth falling on a sphere stays outside it (every response)", "[collision]") {
  for (const std::string& response : response_names()) {
    SimDef def = falling_cloth(16, 0.35);
    def.collisions->response = response;
    // the response's own geometry, one pass per step: a substep's response pushes only pairs
    // closer than half the thickness, so substeps (which iiz's broken limits would start) may
    // leave vertices between half and the whole thickness away, as every step may
    def.substeps.enabled = false;
    def.obstacles.push_back(ball_obstacle(0.3));
    const Model model = build_model(def);
    Stepper stepper(model);
    State s = initial_state(model);
    int contacts = 0;
    double closest = INFINITY;
    for (int i = 0; i < 30; ++i) {
      const StepReport r = stepper.step(model, s);
      contacts += r.collisions.detected;
      CHECK(r.collisions.remaining == 0);
      for (int v = 0; v < s.x.rows(); ++v) closest = std::min(closest, Vec3(s.x.row(v)).norm() - 0.3);
    }
    INFO(response << ": closest " << closest);
    CHECK(contacts > 0);
    // Every vertex stays outside the detection threshold, half the 2 mm thickness. A response
    // pushes its pairs out to the whole thickness, but a resting vertex keeps no velocity from
    // that push (stage_collide.cpp), so it settles back toward the threshold before the next push:
    // between half and the whole thickness is where resting cloth lies.
    CHECK(closest >= 1e-3 - 1e-9);
  }
}

TEST_CASE("two cloths falling on a box obstacle mesh: no crossing, no remaining contacts", "[collision]") {
  for (const std::string& response : response_names()) {
    SimDef def = falling_cloth(10, 0.25);
    def.collisions->response = response;
    MeshDef second = def.meshes[0];
    second.name = "upper";
    second.grid.center = {0.05, 0.3, 0.02};
    def.meshes.push_back(second);
    ObstacleDef box;
    box.name = "table";
    box.shape.kind = ShapeKind::Mesh;
    box.shape.file.mesh = make_box_surface(Vec3(0.5, 0.4, 0.5));
    def.obstacles.push_back(box);
    const RunResult r = run(def, 30);
    INFO(response);
    CHECK(r.steps_with_contacts > 0);
    CHECK(r.max_remaining == 0);
    // the determinant constraints are what keeps triangles from turning over; iiz has none
    if (find_response(response)->keeps_strain_limits) CHECK(r.max_flipped == 0);
  }
}

TEST_CASE("a pair that starts within the threshold is a contact only if it comes closer", "[collision]") {
  // Without this rule such a pair is found again at t = 0 in every iteration, whatever the
  // response does, and the loop runs into the fail-safe (it did, in ball_hits_cloth).
  const double th = 2e-3;
  const DetectOptions opt{th / 2, th, true};
  SECTION("cloth over a sphere") {
    SimDef def = falling_cloth(16, 0.3 + 0.4 * th);
    def.obstacles.push_back(ball_obstacle(0.3));
    const Model model = build_model(def);
    const CollisionGeometry g = collision_geometry(model);
    const std::vector<Pose> poses{model.obstacles[0].pose0};
    const Points x0 = model.X;
    // at rest 0.8 mm above the ball: not approaching, but resting within 3/4 of the gap (1.5 mm),
    // so a contact that the response pushes back to the gap ...
    CHECK(!detect_contacts(model, g, x0, x0, poses, poses, opt).empty());
    // ... and once there (2 mm up), it is not found again: the loop ends
    Points up = x0;
    up.col(1).array() += 0.6 * th;
    CHECK(detect_contacts(model, g, x0, up, poses, poses, opt).empty());
    // moving down to 0.3 mm: within half the start distance (0.4 mm)
    Points x1 = x0;
    x1.col(1).array() -= 0.25 * th;
    CHECK(!detect_contacts(model, g, x0, x1, poses, poses, opt).empty());
  }
  SECTION("two cloths") {
    SimDef def = falling_cloth(8, 0.5);
    MeshDef upper = def.meshes[0];
    upper.name = "upper";
    upper.grid.center = {0.01, 0.5 + 0.4 * th, 0.02};
    def.meshes.push_back(upper);
    const Model model = build_model(def);
    const CollisionGeometry g = collision_geometry(model);
    const Points x0 = model.X;
    CHECK(detect_contacts(model, g, x0, x0, {}, {}, opt).empty());
    Points x1 = x0;  // the upper sheet comes down to 0.3 mm
    for (int v = model.meshes[1].first_vertex; v < x1.rows(); ++v) x1(v, 1) -= 0.25 * th;
    const std::vector<Contact> found = detect_contacts(model, g, x0, x1, {}, {}, opt);
    CHECK(!found.empty());
    // and the final check (threshold 0) finds nothing: they never touch
    CHECK(detect_contacts(model, g, x0, x1, {}, {}, DetectOptions{0, 0, true}).empty());
  }
}

TEST_CASE("sdp: a sheet pushed through another one is separated with the strain constraints kept", "[collision]") {
  // Two stacked sheets of the same grid, held along their borders, the upper one tilted slightly
  // out of the plane (1 mrad) and less within it (0.1 mrad), as deformed layers are: their edges
  // are nearly parallel, and the cross product of two such edges lies almost in the sheets' plane.
  // The upper sheet's candidate bulges 15 mm down in the middle, through the lower one. Rows
  // along the direction between the pairs' nearest points push the sheets apart. Rows along the
  // cross products push them sideways, which the borders and strain limits do not allow: with
  // those, the projection was infeasible even with the rows alone, and the fail-safe left 327
  // contacts.
  SimDef def = falling_cloth(10, 0.0);
  def.materials[0].strain_limits = {{0.99, 1.01}};  // 1 mm on a 10 cm edge
  MeshDef upper = def.meshes[0];
  upper.name = "upper";
  upper.grid.center = {0, 0.01, 0};
  def.meshes.push_back(upper);
  const Model flat = build_model(def);
  for (int m = 0; m < 2; ++m) def.pins.push_back(border_pin(flat, m));
  const Model model = build_model(def);
  Points x0 = model.X;
  const Mat3 tilt =
      (Eigen::AngleAxisd(1e-3, Vec3::UnitZ()) * Eigen::AngleAxisd(1e-4, Vec3::UnitY())).toRotationMatrix();
  const int first = model.meshes[1].first_vertex;
  const Vec3 c(0, 0.01, 0);
  for (int v = first; v < x0.rows(); ++v) x0.row(v) = (c + tilt * (Vec3(x0.row(v)) - c)).transpose();
  Points x = x0;
  for (int v = first; v < x.rows(); ++v) {
    const double u = 2 * x0(v, 0), w = 2 * x0(v, 2);
    x(v, 1) -= 0.015 * std::max(0.0, 1 - u * u) * std::max(0.0, 1 - w * w);
  }
  CollisionHandler handler(model);
  CollisionReport r;
  handler.handle(model, x0, x, {}, {}, r);
  INFO(r.message << " / " << r.error);
  REQUIRE(r.error.empty());
  CHECK(r.detected > 0);
  CHECK(r.remaining == 0);
  CHECK(!r.failsafe);
  CHECK(r.message.empty());  // no fallback level
  check_strain_held(model, x0, x);
}

TEST_CASE("sdp: contacts whose first zones cover most of the mesh are projected as one whole problem", "[collision]") {
  // The upper of two stacked sheets held along its border, its candidate pushed 15 mm down
  // through the lower one everywhere inside the border: the first pass's zones would cover
  // nearly every element, so sdp projects the whole problem at once (collisions.whole_first)
  // instead of growing zones towards it, and that answer separates every pair within the limits.
  SimDef def = falling_cloth(10, 0.0);
  MeshDef upper = def.meshes[0];
  upper.name = "upper";
  upper.grid.center = {0, 0.01, 0};
  def.meshes.push_back(upper);
  const Model flat = build_model(def);
  def.pins.push_back(border_pin(flat, 1));
  const Model model = build_model(def);
  const Points x0 = model.X;
  Points x = x0;
  const int first = model.meshes[1].first_vertex;
  for (int v = first; v < x.rows(); ++v)
    if (std::abs(x0(v, 0)) < 0.49 && std::abs(x0(v, 2)) < 0.49) x(v, 1) -= 0.015;
  CollisionHandler handler(model);
  CollisionReport r;
  handler.handle(model, x0, x, {}, {}, r);
  INFO(r.message << " / " << r.error);
  REQUIRE(r.error.empty());
  CHECK(r.detected > 0);
  CHECK(r.whole_first > 0);
  CHECK(r.remaining == 0);
  CHECK(!r.failsafe);
  check_strain_held(model, x0, x);
}

TEST_CASE("sdp: once a step's zones ran out of passes, its later calls project the whole problem at once",
          "[collision]") {
  // A strip 2 m long held at both ends, limits [0.99, 1.01], its middle pushed 10 cm sideways by a
  // ball: within the zones' 2 + 4 + 8 + 16 rings of 1.25 cm the push cannot spread (it would
  // stretch their border by about 3.6%), so the passes run out and the whole problem's projection,
  // which spreads it over the strip, is kept. The next call of the same whole step (a later
  // substep) projects the whole problem at once; after start_whole_step the zones come first again.
  SheetSpec spec;
  spec.cells = {160, 4};
  spec.size = {2.0, 0.05};
  spec.plane = Plane::XY;
  spec.limits = std::array<double, 2>{0.99, 1.01};
  SimDef def = sheet_def(spec);
  def.materials[0].limiting.mode = StrainMode::Local;
  CollisionDef c;
  c.thickness = 2e-3;
  def.collisions = c;
  PinDef ends;
  ends.name = "ends";
  for (int j = 0; j <= 4; ++j)
    for (const int i : {0, 160}) ends.vertices.push_back(j * 161 + i);
  def.pins.push_back(ends);
  def.obstacles.push_back(ball_obstacle(0.05));
  const Model model = build_model(def);
  const Points x0 = model.X;
  std::vector<Pose> p0(1), p1(1);
  p0[0].t = Vec3(0, 0, -0.06);
  p1[0].t = Vec3(0, 0, 0.04);
  CollisionHandler handler(model);
  auto call = [&] {
    Points x = x0;
    CollisionReport r;
    handler.handle(model, x0, x, p0, p1, r);
    INFO(r.message << " / " << r.error);
    REQUIRE(r.error.empty());
    CHECK(r.remaining == 0);
    CHECK(!r.failsafe);
    check_strain_held(model, x0, x);
    return r;
  };
  handler.start_whole_step();
  const CollisionReport first = call();
  CHECK(first.whole_kept > 0);  // the zones ran out of passes
  CHECK(first.whole_held == 0);
  const CollisionReport second = call();  // the same whole step
  CHECK(second.whole_held > 0);
  CHECK(second.whole_projections == 0);
  CHECK(second.solver_iterations < first.solver_iterations);
  handler.start_whole_step();
  const CollisionReport third = call();  // a new whole step: zones first, as the first call
  CHECK(third.whole_held == 0);
  CHECK(third.whole_kept == first.whole_kept);
  CHECK(third.solver_iterations == first.solver_iterations);
}

TEST_CASE("sdp: where the strain limits cannot hold, the projection still turns no triangle over", "[collision]") {
  // A sheet held along its border, limits [0.99, 1.01], with a ball coming up through it from 1 cm
  // below to 9 cm above its plane: covering the ball stretches the sheet by more than 1%, so no
  // projection meets the contacts within the limits. The level that keeps only each triangle's
  // lower LMI (at a tenth of its limit) meets the rows without turning any triangle over, and its
  // compression stays above that bound.
  SimDef def = falling_cloth(12, 0.0);
  def.materials[0].strain_limits = {{0.99, 1.01}};
  def.pins.push_back(border_pin(build_model(def), 0));
  def.obstacles.push_back(ball_obstacle(0.3));
  const Model model = build_model(def);
  const Points x0 = model.X;
  Points x = x0;
  std::vector<Pose> p0(1), p1(1);
  p0[0].t = Vec3(0, -0.31, 0);
  p1[0].t = Vec3(0, -0.21, 0);
  CollisionHandler handler(model);
  CollisionReport r;
  handler.handle(model, x0, x, p0, p1, r);
  INFO(r.message << " / " << r.error);
  REQUIRE(r.error.empty());
  CHECK(r.detected > 0);
  CHECK(r.remaining == 0);
  CHECK(!r.failsafe);
  CHECK(r.message.rfind("strain limits relaxed to no inversion", 0) == 0);
  std::vector<ElementStrain> tris, tets;
  StrainStats stats;
  measure_strain(model, x, triangle_normals(model, x0), tris, tets, stats);
  CHECK(stats.flipped == 0);
  CHECK(*stats.max_violation > 0.01);      // the limits do not hold (the sheet covers the ball)
  CHECK(stats.min_sigma >= 0.099 - 1e-6);  // the no-inversion bound, to the solver's tolerance
  // every free vertex outside the ball at the end of the step (rows ask for 2 mm)
  for (int v = 0; v < x.rows(); ++v)
    if (!model.pinned[v]) CHECK((Vec3(x.row(v)) - p1[0].t).norm() >= 0.3 + 2e-3 - 1e-6);
}

TEST_CASE("a sheet resting on a box at dt 1/2000 s stays on it: no hop, no tilted planes", "[collision]") {
  // Falling from 2 mm (the thickness) above the top of a 1 x 0.2 x 1 m box: a pair found within
  // half the thickness is pushed out to all of it. Before (issue 17), EPA's plane normal for a
  // triangle 1 mm above the box's middle came out tilted by a few hundredths, whose supporting
  // plane passed through a far corner 7 cm up; with that fixed, the push to the whole thickness
  // in 0.5 ms left the sheet at about 3 m/s, and it rose 26 cm in 0.08 s. Now it rests between
  // half and the whole thickness above the box, every step within its guarantees.
  SimDef def = falling_cloth(8, 0.1 + 2e-3);
  def.dt = 1.0 / 2000;
  def.materials[0].limiting.mode = StrainMode::Global;
  ObstacleDef box;
  box.name = "box";
  box.shape.kind = ShapeKind::Box;
  box.shape.size = Vec3(1, 0.2, 1);
  def.obstacles.push_back(box);
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  int contacts = 0;
  double lowest = INFINITY, highest = -INFINITY;
  for (int i = 0; i < 200; ++i) {
    const StepReport r = stepper.step(model, s);
    INFO("step " << i << ": " << r.verdict.broken());
    REQUIRE(r.verdict.held());
    contacts += r.collisions.detected > 0;
    if (contacts == 0) continue;  // after the first contact
    lowest = std::min(lowest, s.x.col(1).minCoeff() - 0.1);
    highest = std::max(highest, s.x.col(1).maxCoeff() - 0.1);
  }
  INFO("gap above the box after the first contact: " << lowest << " to " << highest << " m");
  CHECK(contacts >= 2);           // it came back down and was pushed again: resting
  CHECK(lowest > 0);              // never through the top
  CHECK(highest <= 2e-3 * 1.01);  // never above the thickness (rows are met within 1%)
}

TEST_CASE("friction: a sheet dropped off-centre on a ball stays draped with mu = 0.8 and slides off with mu = 0",
          "[collision]") {
  // a 0.6 m sheet centred 0.15 m off the top of a ball of radius 0.25 m, 2 cm above it
  auto drop = [](double mu) {
    SheetSpec spec;
    spec.cells = {10, 10};
    spec.size = {0.6, 0.6};
    spec.plane = Plane::XZ;
    spec.center = {0.15, 0.27, 0};
    spec.limits = std::array<double, 2>{0.95, 1.05};
    SimDef def = sheet_def(spec);
    def.dt = 0.01;
    def.materials[0].damping.mass = 0.1;
    CollisionDef c;
    c.thickness = 2e-3;
    def.collisions = c;
    ObstacleDef ball = ball_obstacle(0.25);
    ball.friction = mu;
    def.obstacles.push_back(ball);
    const Model model = build_model(def);
    Stepper stepper(model);
    State s = initial_state(model);
    int held = 0, sticking = 0;
    for (int i = 0; i < 60; ++i) {
      const StepReport r = stepper.step(model, s);
      held += r.verdict.held();
      sticking += r.collisions.sticking;
    }
    struct {
      double y;
      int held, sticking;
    } out{s.x.col(1).mean(), held, sticking};
    return out;
  };
  const auto rough = drop(0.8), smooth = drop(0.0);
  CHECK(rough.held == 60);  // friction keeps every guarantee
  CHECK(smooth.held == 60);
  CHECK(rough.sticking > 0);
  CHECK(smooth.sticking == 0);
  CHECK(rough.y > 0.05);   // still on top of the ball (its centre is at 0, its top at 0.25 m)
  CHECK(smooth.y < -0.2);  // slid off and fell past the ball's middle
}

TEST_CASE("iiz+sl: the strain stage and iiz alternate until the limits hold, and a cap that runs out says so",
          "[collision]") {
  // issue 20's first scene: a 16 x 16 sheet held by two corners falls onto a ball of radius 0.2 m;
  // once it drapes, iiz's pushes stretch it past [0.95, 1.05] in most steps
  auto scene = [](const std::string& response, int alternations) {
    SheetSpec spec;
    spec.cells = {16, 16};
    spec.plane = Plane::XZ;
    spec.center = {0, 0.5, 0};
    spec.limits = std::array<double, 2>{0.95, 1.05};
    SimDef def = sheet_def(spec);
    def.dt = 0.01;
    def.materials[0].cloth.stretch = 500;
    def.materials[0].damping.mass = 0.05;
    def.materials[0].limiting.mode = StrainMode::Local;
    def.pins.push_back(far_corners_pin(spec));
    CollisionDef c;
    c.thickness = 2e-3;
    c.response = response;
    c.alternations = alternations;
    def.collisions = c;
    def.substeps.enabled = false;  // one pass per step: what each response reaches by itself
    ObstacleDef ball = ball_obstacle(0.2);
    ball.position = {0, 0.2, 0};
    def.obstacles.push_back(ball);
    return def;
  };
  struct Outcome {
    int held = 0, alternations = 0, capped = 0, remaining = 0, broken_without_cap_message = 0;
    double worst = 0;
  };
  auto run_steps = [](const SimDef& def) {
    const Model model = build_model(def);
    Stepper stepper(model);
    State s = initial_state(model);
    Outcome o;
    for (int i = 0; i < 30; ++i) {
      const StepReport r = stepper.step(model, s);
      o.held += r.verdict.held();
      o.alternations += r.collisions.alternations;
      o.remaining += r.collisions.remaining;
      o.worst = std::max(o.worst, r.verdict.max_violation);
      const bool capped = r.collisions.message.find("still broken after") != std::string::npos;
      o.capped += capped;
      if (def.collisions->response == "iiz+sl" && !r.verdict.strain && !capped) ++o.broken_without_cap_message;
      if (r.collisions.alternations > 0) CHECK(r.collisions.strain_s > 0);
      if (r.collisions.alternations == 0) CHECK(r.collisions.strain_s == 0);
    }
    return o;
  };
  const Outcome iiz = run_steps(scene("iiz", 10));
  const Outcome alternated = run_steps(scene("iiz+sl", 10));
  const Outcome once = run_steps(scene("iiz+sl", 1));
  INFO("held: iiz " << iiz.held << ", iiz+sl " << alternated.held << ", iiz+sl capped at 1 " << once.held);
  // the last pass of every step is iiz's, so no contact is left whatever the limits
  CHECK(iiz.remaining == 0);
  CHECK(alternated.remaining == 0);
  CHECK(once.remaining == 0);
  CHECK(iiz.alternations == 0);  // plain iiz never alternates
  CHECK(iiz.held < 30);          // the case is one where iiz alone breaks the limits
  CHECK(alternated.alternations > 0);
  CHECK(alternated.held > iiz.held);  // alternating restores them in some of those steps...
  CHECK(once.capped > 0);             // ...where a single alternation runs out and says so
  CHECK(once.alternations <= 30);
  // a step whose limits stay broken always names the cap (the verdict measures the same elements)
  CHECK(alternated.broken_without_cap_message == 0);
  CHECK(once.broken_without_cap_message == 0);
}

TEST_CASE("collisions.trace: one pass per detection, in time order, the last the independent check", "[collision]") {
  for (const std::string& response : {std::string("sdp"), std::string("iiz+sl")}) {
    SimDef def = falling_cloth(12, 0.33);
    def.collisions->response = response;
    def.collisions->trace = true;
    def.substeps.enabled = false;
    def.obstacles.push_back(ball_obstacle(0.3));
    const Model model = build_model(def);
    Stepper stepper(model);
    State s = initial_state(model);
    int with_contacts = 0;
    for (int i = 0; i < 20; ++i) {
      const StepReport r = stepper.step(model, s);
      const CollisionReport& c = r.collisions;
      INFO(response << " step " << i);
      // every detect/project iteration's detection, the one that found nothing (or the fail-safe's
      // start), and the final check; iiz+sl adds that much again per alternation
      REQUIRE(!c.passes.empty());
      CHECK(int(c.passes.size()) == c.iterations + 2 * (1 + c.alternations));
      CHECK(c.passes.back().check);
      CHECK(c.passes.back().contacts == c.remaining);
      int checks = 0;
      for (size_t k = 0; k < c.passes.size(); ++k) {
        checks += c.passes[k].check;
        if (k > 0) CHECK(c.passes[k].t_s >= c.passes[k - 1].t_s);
        CHECK(c.passes[k].violation >= 0);
      }
      CHECK(checks == 1 + c.alternations);
      // the detection time splits into the passes that looked for contacts, the check, the resting pairs
      CHECK(c.detection_passes == int(c.passes.size()) - checks);
      CHECK(c.detection_s + c.check_s + c.resting_s == Approx(c.ccd_s).epsilon(1e-12));
      CHECK(c.check_s > 0);
      // the times are the stage's own: within its detection plus response time
      CHECK(c.passes.back().t_s <= c.ccd_s + c.response_s + 1e-9);
      CHECK(c.trace_s > 0);
      // the first pass sees the strain-limited candidate; the final one the end state the step measured
      CHECK(c.passes.back().violation == Approx(r.strain.max_violation.value_or(0.0)).margin(1e-12));
      with_contacts += c.detected > 0;
      if (c.detected > 0) CHECK(c.passes.front().contacts > 0);
    }
    CHECK(with_contacts > 0);
  }
}

TEST_CASE("layers: a sheet slides on a held sheet as far as it would slide alone (resting pairs)", "[collision]") {
  // A 0.2 m sheet of 8 x 8 cells on a held 1.2 x 0.4 m sheet of 24 x 8 cells, with gravity tilted
  // to tan(theta) = 0.5 along x (the sheets stay horizontal), no friction, no damping, 100 steps
  // at dt 1/200 s. Backward Euler slides a free body by a dt^2 N (N + 1) / 2. 2% is the issue's
  // tolerance for the analytic friction tests; before the resting pairs the sheet slid 22% short
  // (the pairs' rows met the held sheet's edges side-on; collisions.md), and still does with them off.
  const double th = std::atan(0.5), a = 9.81 * std::sin(th), dt = 1.0 / 200;
  const int steps = 100;
  const double exact = a * dt * dt * steps * (steps + 1) / 2;
  auto slide = [&](const std::string& response, bool resting, double mu = 0) {
    SimDef d;
    MaterialDef m;
    m.name = "cloth";
    m.strain_limits = std::array<double, 2>{0.95, 1.05};  // so that the verdict checks limits too
    d.materials.push_back(m);
    MeshDef floor;
    floor.name = "floor";
    floor.grid.size = {1.2, 0.4};
    floor.grid.resolution = {24, 8};
    floor.grid.center = {0.3, 0, 0};
    floor.grid.plane = Plane::XZ;
    MeshDef top = floor;
    top.name = "top";
    top.grid.size = {0.2, 0.2};
    top.grid.resolution = {8, 8};
    top.grid.center = {0, 0.0015, 0};
    d.meshes = {floor, top};
    PinDef held;
    held.name = "held";
    for (int v = 0; v < 25 * 9; ++v) held.vertices.push_back(v);
    d.pins.push_back(held);
    d.gravity = {a, -9.81 * std::cos(th), 0};
    d.dt = dt;
    CollisionDef c;
    c.response = response;
    c.thickness = 1e-3;
    c.resting = resting;
    c.friction = mu;
    d.collisions = c;
    const Model model = build_model(d);
    Stepper stepper(model);
    State s = initial_state(model);
    const int first = model.meshes[1].first_vertex, n = model.meshes[1].num_vertices;
    const double x_start = s.x.middleRows(first, n).col(0).mean();
    for (int k = 0; k < steps; ++k) {
      const StepReport r = stepper.step(model, s);
      REQUIRE(r.verdict.held());  // friction broke no guarantee: no contact left, limits, nothing turned over
      REQUIRE_FALSE(r.collisions.failsafe);
    }
    return s.x.middleRows(first, n).col(0).mean() - x_start;
  };
  for (const char* response : {"sdp", "iiz"}) {
    INFO(response);
    CHECK(slide(response, true) == Approx(exact).epsilon(0.02));
  }
  CHECK(slide("sdp", false) < 0.9 * exact);
  // Coulomb friction between the sheets: with mu = 0.2 the sheet slides at g (sin - mu cos), within
  // the same 2%; with mu = 0.8 (above tan(theta) = 0.5) it stays where it lands: it is let go 0.5 mm
  // above the held sheet and slides freely until it touches, about 0.7 mm in its first three steps
  const double kinetic = 9.81 * (std::sin(th) - 0.2 * std::cos(th)) * dt * dt * steps * (steps + 1) / 2;
  for (const char* response : {"sdp", "iiz"}) {
    INFO(response);
    CHECK(slide(response, true, 0.2) == Approx(kinetic).epsilon(0.02));
    CHECK(std::abs(slide(response, true, 0.8)) < 1e-3);
  }
}
