// Half-space obstacles (a floor, a tilted plane): the exact vertex test, the floor never crossed
// under sdp and iiz, and a frictionless slide down a tilted plane against its analytic answer.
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

TEST_CASE("half-space: a vertex is a contact exactly when its height comes below the threshold", "[collision]") {
  const Model model = build_model(sheet_over_floor(0.01));
  REQUIRE(model.obstacles.size() == 1);
  const Pose p = model.obstacles[0].pose0;
  const Points x0 = model.X;
  SECTION("a vertex that stays above the threshold is none; one that dips below it is one") {
    Points x1 = x0;
    x1(0, 1) = 0.0011;  // threshold 1 mm
    CHECK(detect(model, x0, x1, p, p, 1e-3).empty());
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
    up.t.y() = 0.0085;  // 1.5 mm below the cloth: outside the threshold
    CHECK(detect(model, x0, x0, p, up, 1e-3).empty());
  }
  SECTION("a plane turning under the cloth counts its turn (conservative)") {
    Pose turned = p;
    turned.R = Eigen::AngleAxisd(0.2, Vec3::UnitZ()).toRotationMatrix();  // dips 0.02 m at x = 0.1
    CHECK(!detect(model, x0, x0, p, turned, 1e-3).empty());
  }
}

TEST_CASE("half-space: a sheet dropped on the floor never crosses it (sdp and iiz)", "[collision]") {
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
    // every vertex ends each step at least the detection threshold (half the thickness) up
    CHECK(lowest >= 1e-3 - 1e-12);
    CHECK(s.x.col(1).maxCoeff() < 0.01);  // and it rests there, no hop
  }
}

TEST_CASE("half-space: a sheet on a frictionless tilted plane slides down at g sin(theta)", "[collision]") {
  // tan(theta) = 0.5; the sheet starts at rest on the plane at the gap (2 mm), with no damping.
  // Backward Euler from rest travels g dt^2 n (n + 1) / 2 in n steps: 1% more than g t^2 / 2 at
  // n = 100, so 2% is the analytic answer's tolerance at dt 1/200 s.
  const double theta = std::atan(0.5);
  const Vec3 normal(-std::sin(theta), std::cos(theta), 0.0);
  const Vec3 down_slope(-std::cos(theta), -std::sin(theta), 0.0);
  SheetSpec spec;
  spec.cells = {4, 4};
  spec.size = {0.2, 0.2};
  spec.plane = Plane::XZ;
  SimDef def = sheet_def(spec);
  const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitY(), normal).toRotationMatrix();
  const double dt = 1.0 / 200;
  def.dt = dt;
  CollisionDef c;
  c.thickness = 2e-3;
  def.collisions = c;
  def.obstacles.push_back(plane_obstacle(normal, 0.0));
  Model model = build_model(def);
  // the rest shape turned onto the plane, 2 mm above it
  for (int v = 0; v < model.num_vertices(); ++v)
    model.X.row(v) = (R * model.X.row(v).transpose() + 2e-3 * normal).transpose();
  Stepper stepper(model);
  State s = initial_state(model);
  const Vec3 c0 = s.x.colwise().mean().transpose();
  const int n = 100;
  for (int i = 0; i < n; ++i) {
    const StepReport r = stepper.step(model, s);
    REQUIRE(r.verdict.held());
  }
  const Vec3 moved = s.x.colwise().mean().transpose() - c0;
  const double t = n * dt, expected = 0.5 * 9.81 * std::sin(theta) * t * t;
  CHECK(moved.dot(down_slope) == Approx(expected).epsilon(0.02));
  CHECK(std::abs(moved.dot(normal)) < 2e-3);  // it stays on the plane
  for (int v = 0; v < model.num_vertices(); ++v) CHECK(normal.dot(s.x.row(v).transpose()) >= 1e-3 - 1e-12);
}
