// Half-space obstacles (a floor, a tilted plane): the exact vertex test, the floor never crossed
// under every response (sdp, iiz, iiz+sl), and a frictionless slide down a tilted plane against
// its analytic answer.
#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "bench/fixtures.hpp"
#include "engine/collision/detect.hpp"
#include "engine/registry.hpp"
#include "engine/step/step.hpp"

using namespace taut;

namespace {

ObstacleDef plane_obstacle(const Vec3& normal, double offset) {
  ObstacleDef o;
  o.name = "plane";
  o.shape.kind = ShapeKind::Plane;
  o.shape.normal = normal;
  o.shape.offset = offset;
  return o;
}

// A 4 x 4-cell sheet of 0.2 m in the XZ plane at height y, over a floor at 0.
SimDef sheet_over_floor(double y) {
  SheetSpec spec;
  spec.cells = {4, 4};
  spec.size = {0.2, 0.2};
  spec.plane = Plane::XZ;
  spec.center = {0, y, 0};
  SimDef def = sheet_def(spec);
  def.dt = 0.01;
  CollisionDef c;
  c.thickness = 2e-3;
  def.collisions = c;
  def.obstacles.push_back(plane_obstacle(Vec3::UnitY(), 0.0));
  return def;
}

std::vector<Contact> detect(const Model& model, const Points& x0, const Points& x1, const Pose& p0, const Pose& p1,
                            double threshold) {
  DetectOptions opt;
  opt.threshold = threshold;
  opt.gap = 2 * threshold;
  opt.self = false;
  return detect_contacts(model, collision_geometry(model), x0, x1, {p0}, {p1}, opt);
}

}  // namespace

TEST_CASE("half-space: a vertex is a contact exactly when it ends within the gap, or crosses at zero threshold",
          "[collision]") {
  const Model model = build_model(sheet_over_floor(0.01));
  REQUIRE(model.obstacles.size() == 1);
  const Pose p = model.obstacles[0].pose0;
  const Points x0 = model.X;
  SECTION("a vertex that ends beyond the gap, or at it, is none; one that ends within it is one") {
    Points x1 = x0;
    x1(0, 1) = 0.0021;  // threshold 1 mm, gap 2 mm
    CHECK(detect(model, x0, x1, p, p, 1e-3).empty());
    x1(0, 1) = 0.002;  // where the row put it: not found again
    CHECK(detect(model, x0, x1, p, p, 1e-3).empty());
    x1(0, 1) = 0.0019;  // a resting vertex sinking: a contact at every step
    CHECK(detect(model, x0, x1, p, p, 1e-3).size() == 1);
    CHECK(detect(model, x0, x1, p, p, 0.0).empty());  // the final check: it did not cross
    x1(0, 1) = 0.0009;
    const auto c = detect(model, x0, x1, p, p, 1e-3);
    REQUIRE(c.size() == 1);
    CHECK(c[0].kind == Contact::Kind::Plane);
    CHECK(c[0].p[0].vertex == 0);
    CHECK(c[0].normal.isApprox(Vec3::UnitY()));
    CHECK(c[0].gap == Approx(2e-3));  // the row asks for the gap above the plane
  }
  SECTION("a vertex that passes right through is found, at zero threshold too (the final check)") {
    Points x1 = x0;
    x1(5, 1) = -0.3;
    CHECK(detect(model, x0, x1, p, p, 1e-3).size() == 1);
    CHECK(detect(model, x0, x1, p, p, 0.0).size() == 1);
  }
  SECTION("a floor rising through resting cloth finds every vertex") {
    Pose up = p;
    up.t.y() = 0.02;
    CHECK(int(detect(model, x0, x0, p, up, 1e-3).size()) == model.num_vertices());
    up.t.y() = 0.0075;  // 2.5 mm below the cloth: beyond the gap
    CHECK(detect(model, x0, x0, p, up, 1e-3).empty());
  }
  SECTION("a plane turning under the cloth counts its turn (conservative)") {
    Pose turned = p;
    turned.R = Eigen::AngleAxisd(0.2, Vec3::UnitZ()).toRotationMatrix();  // dips 0.02 m at x = 0.1
    CHECK(!detect(model, x0, x0, p, turned, 1e-3).empty());
  }
}

TEST_CASE("half-space: a sheet dropped on the floor never crosses it (every response)", "[collision]") {
  for (const std::string& response : response_names()) {
    SimDef def = sheet_over_floor(0.1);
    def.collisions->response = response;
    const Model model = build_model(def);
    Stepper stepper(model);
    State s = initial_state(model);
    int with_contacts = 0;
    double lowest = 1;
    for (int i = 0; i < 60; ++i) {
      const StepReport r = stepper.step(model, s);
      INFO(response << " step " << i);
      REQUIRE(r.verdict.held());
      CHECK(r.collisions.remaining == 0);
      with_contacts += r.collisions.detected > 0;
      lowest = std::min(lowest, s.x.col(1).minCoeff());
    }
    INFO(response);
    CHECK(with_contacts > 0);  // it landed (0.1 m takes about 0.14 s)
    // every vertex ends each step at least the detection threshold (half the thickness) up; a
    // resting one at the gap (2 mm) to 0.1%
    CHECK(lowest >= 1e-3 - 1e-12);
    CHECK(s.x.col(1).maxCoeff() < 0.01);  // and it rests there, no hop
  }
}

namespace {

// A 4 x 4-cell sheet of 0.2 m lying at rest on a plane tilted to tan(theta) = 0.5 (2 mm above it,
// the gap), no damping, friction mu against it; returns how far its centre moved down the slope
// and off the plane in `steps` steps of dt, and the lowest vertex height above the plane.
struct Slide {
  double down = 0, off = 0, lowest = 1;
  int sticking = 0, sliding = 0;
};
Slide slide(double mu, double dt, int steps) {
  const double theta = std::atan(0.5);
  const Vec3 normal(-std::sin(theta), std::cos(theta), 0.0);
  const Vec3 down_slope(-std::cos(theta), -std::sin(theta), 0.0);
  SheetSpec spec;
  spec.cells = {4, 4};
  spec.size = {0.2, 0.2};
  spec.plane = Plane::XZ;
  SimDef def = sheet_def(spec);
  def.dt = dt;
  CollisionDef c;
  c.thickness = 2e-3;
  def.collisions = c;
  def.obstacles.push_back(plane_obstacle(normal, 0.0));
  def.obstacles.back().friction = mu;
  Model model = build_model(def);
  const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitY(), normal).toRotationMatrix();
  for (int v = 0; v < model.num_vertices(); ++v)
    model.X.row(v) = (R * model.X.row(v).transpose() + 2e-3 * normal).transpose();
  Stepper stepper(model);
  State s = initial_state(model);
  const Vec3 c0 = s.x.colwise().mean().transpose();
  Slide out;
  for (int i = 0; i < steps; ++i) {
    const StepReport r = stepper.step(model, s);
    REQUIRE(r.verdict.held());
    out.sticking += r.collisions.sticking;
    out.sliding += r.collisions.sliding;
    for (int v = 0; v < model.num_vertices(); ++v)
      out.lowest = std::min(out.lowest, normal.dot(s.x.row(v).transpose()));
  }
  const Vec3 moved = s.x.colwise().mean().transpose() - c0;
  out.down = moved.dot(down_slope);
  out.off = moved.dot(normal);
  return out;
}

}  // namespace

TEST_CASE("half-space: a sheet on a frictionless tilted plane slides down at g sin(theta)", "[collision]") {
  // Backward Euler from rest travels g dt^2 n (n + 1) / 2 in n steps: 1% more than g t^2 / 2 at
  // n = 100, so 2% is the analytic answer's tolerance at dt 1/200 s.
  const double theta = std::atan(0.5), t = 0.5;
  const Slide s = slide(0.0, 1.0 / 200, 100);
  CHECK(s.down == Approx(0.5 * 9.81 * std::sin(theta) * t * t).epsilon(0.02));
  CHECK(std::abs(s.off) < 2e-3);       // it stays on the plane
  CHECK(s.lowest >= 1e-3 - 1e-12);     // never closer than the detection threshold
  CHECK(s.sticking + s.sliding == 0);  // no friction pass without friction
}

TEST_CASE("half-space: Coulomb friction holds a sheet on a slope with mu = 0.8 and lets it slide with mu = 0.2",
          "[collision]") {
  const double theta = std::atan(0.5), t = 0.5, g = 9.81;
  SECTION("mu = 0.8 > tan(theta): it stays put") {
    const Slide s = slide(0.8, 1.0 / 200, 200);  // 1 s
    INFO("moved " << s.down << " m down the slope");
    CHECK(std::abs(s.down) < 1e-4);  // 0.1 mm in 1 s, where frictionless it goes 2.2 m
    CHECK(s.sticking > 0);
    CHECK(s.lowest >= 1e-3 - 1e-12);
  }
  SECTION("mu = 0.2 < tan(theta): it slides at g (sin(theta) - mu cos(theta))") {
    const double mu = 0.2;
    const Slide s = slide(mu, 1.0 / 200, 100);  // 0.5 s of sliding
    const double expected = 0.5 * g * (std::sin(theta) - mu * std::cos(theta)) * t * t;
    INFO("moved " << s.down << " m, expected " << expected);
    CHECK(s.down == Approx(expected).epsilon(0.02));
    CHECK(s.sliding > 0);
  }
}
