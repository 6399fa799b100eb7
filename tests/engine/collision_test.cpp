#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <random>

#include "engine/collision/ccd.hpp"
#include "engine/collision/convex.hpp"
#include "engine/collision/response.hpp"
#include "engine/measure/strain.hpp"
#include "engine/mesh/generators.hpp"
#include "engine/step/step.hpp"

using namespace taut;

namespace {

Pose pose(const Vec3& t, const Vec3& axis, double angle) {
  Pose p;
  p.R = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  p.t = t;
  return p;
}

Pose lerp_pose(const Pose& a, const Pose& b, double s) {
  const Eigen::Quaterniond qa(a.R), qb(b.R);
  Pose p;
  p.R = qa.slerp(s, qb).toRotationMatrix();
  p.t = (1 - s) * a.t + s * b.t;
  return p;
}

}  // namespace

TEST_CASE("convex support functions of the shapes", "[collision]") {
  ConvexBody s;
  s.kind = ShapeKind::Sphere;
  s.radius = 0.5;
  CHECK((convex_support(s, Vec3(0, 3, 0)) - Vec3(0, 0.5, 0)).norm() < 1e-15);
  ConvexBody c;
  c.kind = ShapeKind::Capsule;
  c.radius = 0.1;
  c.half_length = 0.4;
  CHECK((convex_support(c, Vec3(0, -1, 0)) - Vec3(0, -0.5, 0)).norm() < 1e-15);
  CHECK((convex_support(c, Vec3(1, 0.01, 0)) -
         Vec3(0.1 * Vec3(1, 0.01, 0).normalized().x(), 0.4 + 0.1 * Vec3(1, 0.01, 0).normalized().y(), 0))
            .norm() < 1e-15);
  ConvexBody b;
  b.kind = ShapeKind::Box;
  b.half = {1, 2, 3};
  CHECK((convex_support(b, Vec3(-1, 1, -1)) - Vec3(-1, 2, -3)).norm() == 0);
}

TEST_CASE("convex swept test never misses a sampled contact (sphere, box, capsule; moving and turning)",
          "[collision]") {
  // Ground truth by dense sampling of the step: the triangle's corners move linearly, the body
  // along the slerp of its poses. The sphere's exact distance is known in closed form; for the
  // box and capsule we test corner-only contacts (a corner within the margin of the shape).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  const double margin = 0.01;
  int hits = 0, sampled_contacts = 0;
  for (int kind = 0; kind < 3; ++kind) {
    ConvexBody body;
    body.kind = kind == 0 ? ShapeKind::Sphere : kind == 1 ? ShapeKind::Box : ShapeKind::Capsule;
    body.radius = 0.3;
    body.half = {0.3, 0.2, 0.25};
    body.half_length = 0.2;
    for (int trial = 0; trial < 400; ++trial) {
      const Pose p0 = pose(Vec3(u(rng), u(rng), u(rng)) * 0.1, Vec3(u(rng), u(rng), u(rng)), u(rng));
      const Pose p1 = pose(p0.t + Vec3(u(rng), u(rng), u(rng)) * 0.1, Vec3(u(rng), u(rng), u(rng)), u(rng));
      Corners a0, a1;
      for (int k = 0; k < 3; ++k) {
        a0[k] = Vec3(u(rng), u(rng), u(rng)) * 0.6;
        a1[k] = a0[k] + Vec3(u(rng), u(rng), u(rng)) * 0.3;
      }
      bool contact = false;
      for (int i = 0; i <= 200 && !contact; ++i) {
        const double s = i / 200.0;
        const Pose ps = lerp_pose(p0, p1, s);
        Corners a;
        for (int k = 0; k < 3; ++k) a[k] = (1 - s) * a0[k] + s * a1[k];
        if (kind == 0) {
          contact = point_triangle_distance(ps.t, a[0], a[1], a[2]) <= body.radius + margin;
        } else {
          for (int k = 0; k < 3 && !contact; ++k) {
            const Vec3 y = ps.R.transpose() * (a[k] - ps.t);
            if (kind == 1) {
              const Vec3 d = (y.cwiseAbs() - body.half).cwiseMax(0.0);
              contact = d.norm() <= margin;
            } else {
              const Vec3 axis_pt(0, std::clamp(y.y(), -body.half_length, body.half_length), 0);
              contact = (y - axis_pt).norm() <= body.radius + margin;
            }
          }
        }
      }
      const bool hit = convex_swept_hit(body, p0, p1, a0, a1, margin);
      if (contact) {
        ++sampled_contacts;
        CHECK(hit);  // a miss here would be a false negative
      }
      hits += hit;
    }
  }
  CHECK(sampled_contacts > 100);  // the random cases do exercise contacts
  CHECK(hits >= sampled_contacts);
}

TEST_CASE("convex plane: a supporting plane of the shape at the start's closest direction", "[collision]") {
  ConvexBody s;
  s.kind = ShapeKind::Sphere;
  s.radius = 0.5;
  const Pose p0 = pose(Vec3::Zero(), Vec3::UnitY(), 0), p1 = pose(Vec3(0, 0.1, 0), Vec3::UnitY(), 0.3);
  // a small triangle above the sphere, its centroid on the +y axis
  const Corners a0{Vec3(-0.05, 0.6, -0.05), Vec3(0.05, 0.6, -0.05), Vec3(0, 0.6, 0.08)};
  const ConvexPlane pl = convex_plane(s, p0, p1, a0, 0.002);
  // the best direction is +y; seen from the end pose it is R1 * y = y (rotation about y)
  CHECK(pl.normal.y() == Approx(1).margin(1e-3));
  CHECK(pl.start_gap == Approx(0.1).margin(1e-3));
  // offset: sphere top at the end (0.6) plus the margin
  CHECK(pl.offset == Approx(0.602).margin(1e-3));
}

namespace {

// A square cloth above an obstacle or another cloth, falling under gravity.
SimDef falling_cloth(int n, double y) {
  SimDef def;
  def.dt = 1.0 / 100;
  def.steps = 40;
  MaterialDef m;
  m.name = "cloth";
  m.cloth.stretch = 200;
  m.strain_limits = {{0.9, 1.1}};
  m.limiting.mode = StrainMode::Local;
  def.materials.push_back(m);
  MeshDef mesh;
  mesh.name = "sheet";
  mesh.grid.resolution = {n, n};
  mesh.grid.size = {1.0, 1.0};
  mesh.grid.plane = Plane::XZ;
  mesh.grid.center = {0, y, 0};
  def.meshes.push_back(mesh);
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

// The border of a unit sheet from falling_cloth (mesh `m` of `flat`), as a pin group.
PinDef border_pin(const Model& flat, int m) {
  PinDef pin;
  pin.name = "border" + std::to_string(m);
  pin.mesh = m;
  const MeshInfo& mi = flat.meshes[m];
  for (int v = 0; v < mi.num_vertices; ++v) {
    const Vec3 p = flat.X.row(mi.first_vertex + v).transpose();
    if (std::max(std::abs(p.x()), std::abs(p.z())) > 0.5 - 1e-9) pin.vertices.push_back(v);
  }
  return pin;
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

}  // namespace

TEST_CASE("cloth falling on a sphere stays outside it (sdp and iiz)", "[collision]") {
  for (const char* response : {"sdp", "iiz"}) {
    SimDef def = falling_cloth(16, 0.35);
    def.collisions->response = response;
    def.obstacles.push_back(ball_obstacle(0.3));
    const Model model = build_model(def);
    Stepper stepper(model);
    State s = initial_state(model);
    int contacts = 0;
    for (int i = 0; i < 30; ++i) {
      const StepReport r = stepper.step(model, s);
      contacts += r.collisions.detected;
      CHECK(r.collisions.remaining == 0);
      // every vertex at least (nearly) the thickness outside the ball: the constraints ask for
      // 2 mm and the solver meets them to its tolerance (1e-8 relative)
      for (int v = 0; v < s.x.rows(); ++v) CHECK(Vec3(s.x.row(v)).norm() >= 0.3 + 2e-3 - 1e-6);
    }
    INFO(response);
    CHECK(contacts > 0);
  }
}

TEST_CASE("two cloths falling on a box obstacle mesh: no crossing, no remaining contacts", "[collision]") {
  for (const char* response : {"sdp", "iiz"}) {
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
    if (std::string(response) == "sdp") CHECK(r.max_flipped == 0);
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
    // at rest 0.8 mm above the ball: inside the 1 mm threshold, but not approaching
    CHECK(detect_contacts(model, g, x0, x0, poses, poses, opt).empty());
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
  std::vector<ElementStrain> tris, tets;
  StrainStats stats;
  measure_strain(model, x, triangle_normals(model, x0), tris, tets, stats);
  CHECK(stats.flipped == 0);
  CHECK(*stats.max_violation <= 1e-6);  // the limits hold to the solver's tolerance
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
