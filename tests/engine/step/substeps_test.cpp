// Substeps planned from obstacle speed (engine/step/substeps.hpp), and the clean stop where an
// obstacle presses a pinned sheet further than its limits allow.
#include <catch2/catch.hpp>

#include "bench/fixtures.hpp"
#include "engine/registry.hpp"
#include "engine/step/step.hpp"
#include "engine/step/substeps.hpp"

using namespace taut;

namespace {

// A ball obstacle of `radius` starting at `position` and moving at `velocity`, and sdp collisions
// with a 2 mm thickness, added to d (dt 0.01 s).
void add_moving_ball(SimDef& d, double radius, const Vec3& position, const Vec3& velocity) {
  ObstacleDef ball;
  ball.name = "ball";
  ball.shape.kind = ShapeKind::Sphere;
  ball.shape.radius = radius;
  ball.position = position;
  ball.velocity = velocity;
  d.obstacles.push_back(ball);
  CollisionDef c;
  c.thickness = 2e-3;
  d.collisions = c;
  d.dt = 0.01;
}

// A 1 x 1 m sheet of n x n cells in the XY plane around the origin, limits [0.95, 1.05], hanging
// by its top corners, and a ball of radius 0.1 m starting 0.15 m behind its middle at `speed`
// m/s along +z (through the sheet).
SimDef ball_through_sheet(int n, double speed) {
  SheetSpec spec;
  spec.cells = {n, n};
  spec.limits = std::array<double, 2>{0.95, 1.05};
  SimDef d = sheet_def(spec);
  d.pins.push_back(far_corners_pin(spec));
  add_moving_ball(d, 0.1, Vec3(0, 0, -0.15), Vec3(0, 0, speed));
  return d;
}

}  // namespace

TEST_CASE("substeps plan: an obstacle moving into the cloth gets substeps by its speed and the element size",
          "[step][substeps]") {
  // 8 x 8 cells of 1 m: the shortest edges the ball may touch are 0.125 m
  auto plan = [](double speed, double z, double travel) {
    SimDef d = ball_through_sheet(8, speed);
    d.obstacles[0].position.z() = z;
    d.substeps.obstacle_travel = travel;
    const Model m = build_model(d);
    return plan_substeps(m, initial_state(m));
  };
  CHECK(plan(10, -0.15, 1.0).n == 1);  // 0.1 m in the step: less than an edge
  const SubstepPlan fast = plan(30, -0.15, 1.0);
  CHECK(fast.n == 3);  // 0.3 m over edges of 0.125 m
  CHECK(fast.why.find("obstacle 'ball' moves 0.3 m in the step") == 0);
  CHECK(plan(30, -0.15, 0.5).n == 5);  // half an edge per substep
  CHECK(plan(30, -5.0, 1.0).n == 1);   // too far away to reach the sheet in the step
  CHECK(plan(30, -0.15, 0.0).n == 1);  // planning off
}

TEST_CASE("substeps: a ball at 20 m/s through a hanging sheet holds every guarantee in planned substeps",
          "[step][substeps]") {
  // 12 x 12 cells (edges of 0.083 m), the ball moves 0.2 m per step. In one pass per step the
  // collision projection must relax the limits (sigma up to about 9 by step 5); with the
  // substeps its speed asks for, every step holds.
  const int steps = 6;
  SimDef d = ball_through_sheet(12, 20);
  {
    SimDef off = d;
    off.substeps.enabled = false;
    const Model m = build_model(off);
    State s = initial_state(m);
    Stepper stepper(m);
    int broken = 0;
    for (int k = 0; k < steps; ++k) broken += !stepper.step(m, s).verdict.held();
    CHECK(broken >= 3);
  }
  const Model m = build_model(d);
  State s = initial_state(m);
  Stepper stepper(m);
  for (int k = 0; k < steps; ++k) {
    const StepReport r = stepper.step(m, s);
    INFO("step " << k << ": " << r.verdict.broken());
    CHECK(r.verdict.held());
    if (k == 0) {
      CHECK(r.substeps_planned == 2);  // 0.2 m over edges of 0.083 m, 2 edges per substep (the default)
      REQUIRE_FALSE(r.verdict.used.empty());
      CHECK(r.verdict.used.back().find("substeps: 2 planned: obstacle 'ball'") == 0);
    }
    CHECK(r.substeps >= r.substeps_planned);
    CHECK(r.total >= r.discarded);
  }
  CHECK(s.t == Approx(steps * d.dt));
}

TEST_CASE("substeps: only the part of a step that broke is split finer, and the parts that held stand",
          "[step][substeps]") {
  // No planned substeps (obstacle_travel 0): the ball at 20 m/s through the 12 x 12 sheet. The
  // first step holds in one pass; the second breaks the limits in one pass. Its pieces that hold
  // stand and only those that break are split (before, the whole step was tried again in 2, 4,
  // 8 ... equal substeps), so it holds with pieces of more than one length: fewer substeps than
  // dt over its shortest.
  SimDef d = ball_through_sheet(12, 20);
  d.substeps.obstacle_travel = 0;
  const Model m = build_model(d);
  State s = initial_state(m);
  Stepper stepper(m);
  REQUIRE(stepper.step(m, s).substeps == 1);
  {
    SimDef off = d;
    off.substeps.enabled = false;
    const Model mo = build_model(off);
    State so = s;
    Stepper one(mo);
    REQUIRE_FALSE(one.step(mo, so).verdict.held());  // (or there is nothing to split)
  }
  const StepReport r = stepper.step(m, s);
  INFO(r.verdict.broken() << "; substeps " << r.substeps << ", finest dt / " << r.substeps_finest);
  CHECK(r.verdict.held());
  CHECK(r.substeps_planned == 1);
  CHECK(r.substeps_finest >= 4);
  CHECK(r.substeps < r.substeps_finest);
  REQUIRE_FALSE(r.verdict.used.empty());
  CHECK(r.verdict.used.back().find("pieces that did not hold split down to dt / " +
                                   std::to_string(r.substeps_finest)) != std::string::npos);
  CHECK(s.t == Approx(2 * d.dt));
  CHECK(s.step == 2);
  CHECK(r.total >= r.discarded);
}

TEST_CASE("substeps: a ball pressing a sheet pinned at its corners past its limits stops cleanly, naming both",
          "[step][substeps]") {
  // An 8 x 8 sheet of 1 m lying in the XZ plane, pinned at its four corners, a ball of radius
  // 0.1 m moving down through its middle at 10 m/s. With stretch at most 1.05 the middle can sag
  // about 0.23 m; the ball's lowest point passes 0.25 m below the sheet in step 2, and since the
  // ball has infinite mass no configuration meets the limits and the contacts there.
  SheetSpec spec;
  spec.plane = Plane::XZ;
  spec.limits = std::array<double, 2>{0.95, 1.05};
  SimDef d = sheet_def(spec);
  d.gravity = Vec3::Zero();
  PinDef corners;
  corners.name = "corners";
  corners.vertices = {0, 8, 72, 80};
  d.pins.push_back(corners);
  ObstacleDef ball;
  ball.name = "ball";
  ball.shape.radius = 0.1;
  ball.position = Vec3(0, 0.15, 0);
  ball.velocity = Vec3(0, -10, 0);
  d.obstacles.push_back(ball);
  d.collisions = CollisionDef{};
  d.collisions->thickness = 2e-3;
  d.dt = 0.01;
  d.substeps.max = 4;  // the certificate holds for any substeps; 4 keeps the test short
  const Model m = build_model(d);
  State s = initial_state(m);
  Stepper stepper(m);
  int held = 0;
  try {
    for (int k = 0; k < 5; ++k) held += stepper.step(m, s).verdict.held();
    FAIL("the run did not stop");
  } catch (const StepError& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(e.stage == "collide");
    CHECK(e.step >= 1);
    CHECK(held == e.step);  // every step before it held
    CHECK(msg.find("mesh 'sheet': its strain limits and the ") != std::string::npos);
    CHECK(msg.find("obstacle(s) 'ball'") != std::string::npos);
    CHECK(msg.find("while pins 'corners' hold it") != std::string::npos);
    CHECK(msg.find("certified infeasible") != std::string::npos);
    CHECK(msg.find("substeps.max = 4") != std::string::npos);
  }
}

TEST_CASE("substeps: a spent budget_s starts no finer retry", "[step][substeps]") {
  // An edge of a 1 x 0.5 m sheet turned 0.6 pi in one step: no frames admit it whole, it holds in two
  // substeps (verdict_test.cpp). With a budget already spent after the first try, the step fails
  // with the first try's error instead of retrying.
  SimDef d = twisted_sheet();
  const PinTransform turn = edge_turn(0.6);
  for (double budget : {0.0, 1e-9}) {
    d.substeps.budget_s = budget;
    const Model m = build_model(d);
    State s = initial_state(m);
    set_pin_transform(m, s, 1, turn);
    Stepper stepper(m);
    if (budget == 0) {
      const StepReport r = stepper.step(m, s);
      CHECK(r.verdict.held());
      CHECK(r.substeps == 2);
    } else {
      CHECK_THROWS_AS(stepper.step(m, s), StepError);
    }
  }
}

TEST_CASE("substeps: under sdp's whole-problem projections the strain stage solves the whole mesh in one frame round",
          "[step][substeps]") {
  // A strip 2 m long pinned at both ends, limits [0.99, 1.01], global or local strain limiting, a ball of
  // radius 5 cm moving 10 cm across its middle in the step (5 planned substeps over edges of
  // 1.25 cm). In the first substep the collision zones cannot spread the push (response_test.cpp)
  // and run out of passes, so the whole problem's projection is kept and the later substeps'
  // calls project it first (collisions.whole_held). Their strain stage then projects the whole
  // mesh in one frame round, in either mode (strain_limiting.single_round): its answer is only
  // that projection's target. The step still holds every guarantee.
  SheetSpec spec;
  spec.cells = {160, 4};
  spec.size = {2.0, 0.05};
  spec.limits = std::array<double, 2>{0.99, 1.01};
  SimDef d = sheet_def(spec);
  d.gravity = Vec3::Zero();
  PinDef ends;
  ends.name = "ends";
  for (int j = 0; j <= 4; ++j)
    for (const int i : {0, 160}) ends.vertices.push_back(j * 161 + i);
  d.pins.push_back(ends);
  add_moving_ball(d, 0.05, Vec3(0, 0, -0.06), Vec3(0, 0, 10));
  for (const StrainMode mode : {StrainMode::Global, StrainMode::Local}) {
    d.materials[0].limiting.mode = mode;
    const Model m = build_model(d);
    State s = initial_state(m);
    Stepper stepper(m);
    const StepReport r = stepper.step(m, s);
    INFO(strain_mode_name(mode) << ": " << r.verdict.broken());
    CHECK(r.verdict.held());
    CHECK(r.collisions.whole_kept > 0);
    CHECK(r.collisions.whole_held > 0);
    // one per substep after the hold began, none before it
    CHECK(r.limiting.single_round > 0);
    CHECK(r.limiting.single_round < r.substeps);
    // local mode's held substeps project the whole mesh too (their answer is only a target)
    CHECK(r.limiting.mode_used == (mode == StrainMode::Global ? "global" : "local+global"));
  }
}
