#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <random>

#include "bench/fixtures.hpp"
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

TEST_CASE("convex swept test never misses a sampled contact (sphere, box, capsule: moving and turning)",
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

ObstacleInfo shape_info(ShapeKind kind) {
  ObstacleInfo o;
  o.name = "o";
  o.shape.kind = kind;
  o.shape.radius = 0.1;
  o.shape.length = 0.2;
  o.shape.size = Vec3(0.3, 0.2, 0.1);
  o.bound_radius = kind == ShapeKind::Box ? o.shape.size.norm() / 2 : 0.2;
  return o;
}

// Distance from a body-frame point to the shape (0 inside).
double shape_distance(const ObstacleInfo& o, const Vec3& y) {
  switch (o.shape.kind) {
    case ShapeKind::Sphere:
      return std::max(0.0, y.norm() - o.shape.radius);
    case ShapeKind::Capsule: {
      const Vec3 axis(0, std::clamp(y.y(), -o.shape.length / 2, o.shape.length / 2), 0);
      return std::max(0.0, (y - axis).norm() - o.shape.radius);
    }
    default:
      return (y.cwiseAbs() - o.shape.size / 2).cwiseMax(0.0).norm();
  }
}

}  // namespace

TEST_CASE("circumscribed meshes contain their shape and stand off it by at most their sagitta", "[collision]") {
  for (ShapeKind kind : {ShapeKind::Sphere, ShapeKind::Capsule, ShapeKind::Box}) {
    const ObstacleInfo o = shape_info(kind);
    const ConvexBody b = convex_body(o);
    const double want = 5e-4;
    const CircumscribedMesh cm = circumscribed_mesh(o, want);
    INFO("shape " << int(kind) << ", sagitta " << cm.sagitta);
    REQUIRE(cm.available);
    CHECK(cm.sagitta <= want);
    if (kind == ShapeKind::Box) CHECK(cm.sagitta == 0);
    // every face's plane supports the shape (rounding of the plane's own terms, 1e-15 m here)
    double worst = -1;
    for (int f = 0; f < cm.mesh.f.rows(); ++f) {
      const Vec3 a = cm.mesh.x.row(cm.mesh.f(f, 0)), c = cm.mesh.x.row(cm.mesh.f(f, 1)),
                 d = cm.mesh.x.row(cm.mesh.f(f, 2));
      const Vec3 n = (c - a).cross(d - a).normalized();
      worst = std::max(worst, n.dot(convex_support(b, n)) - n.dot(a));
    }
    CHECK(worst <= 1e-15);
    // and no vertex stands further off the shape than the sagitta
    for (int v = 0; v < cm.mesh.x.rows(); ++v) CHECK(shape_distance(o, cm.mesh.x.row(v)) <= cm.sagitta + 1e-15);
  }
}

TEST_CASE("final check's ground truth: a moving sphere or capsule against a moving cloth, densely sampled",
          "[collision]") {
  // Two cloth triangles (5 cm) and a shape moving on random straight paths. Truth by sampling the
  // step at 400 times: the least distance between the shape's core (centre, or its axis at 1 mm
  // spacing) and either triangle. The ground truth (circumscribed mesh, triangle CCD, thickness 0)
  // must find every pair that starts clear and comes 1 mm inside the shape (no false negative) and none that stays
  // 1 mm further out than the sagitta and the turn's chord (the sampling's own slack).
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int inside = 0, outside = 0;
  for (ShapeKind kind : {ShapeKind::Sphere, ShapeKind::Capsule}) {
    SheetSpec spec;
    spec.cells = {1, 1};
    spec.size = {0.05, 0.05};
    SimDef d = sheet_def(spec);
    ObstacleDef ob;
    ob.name = "shape";
    ob.shape.kind = kind;
    ob.shape.radius = 0.1;
    ob.shape.length = 0.2;
    d.obstacles.push_back(ob);
    d.collisions = CollisionDef{};
    d.collisions->thickness = 2e-3;
    const Model m = build_model(d);
    const CollisionGeometry g = collision_geometry(m);
    REQUIRE(g.obstacles[0].has_check);
    const double sag = g.obstacles[0].sagitta;
    CHECK(sag <= 1e-3);  // half the thickness
    DetectOptions truth_opt;
    truth_opt.ground_truth = true;
    for (int trial = 0; trial < 500; ++trial) {
      // turns of up to 0.4 rad in the step; the check grows by the chord of that turn (detect.cpp)
      const Pose p0 = pose(Vec3::Zero(), Vec3(u(rng), u(rng), u(rng)), 0.2 * u(rng));
      const Pose p1 = pose(Vec3(u(rng), u(rng), u(rng)) * 0.1, Vec3(u(rng), u(rng), u(rng)), 0.2 * u(rng));
      const double turn = std::acos(std::clamp(((p0.R.transpose() * p1.R).trace() - 1) / 2, -1.0, 1.0));
      // the grown mesh stands off by at most the sagitta plus twice the chord (bound radius 0.2,
      // least face distance about 0.1)
      const double grown = sag + 2 * 0.2 * (1 - std::cos(turn / 2));
      const Vec3 off0 = Vec3(u(rng), u(rng), u(rng)) * 0.25, off1 = off0 + Vec3(u(rng), u(rng), u(rng)) * 0.15;
      Points x0 = m.X, x1 = m.X;
      for (int v = 0; v < m.num_vertices(); ++v) {
        x0.row(v) += off0.transpose();
        x1.row(v) += off1.transpose() + 0.01 * Vec3(u(rng), u(rng), u(rng)).transpose();
      }
      double least = INFINITY, start = INFINITY;
      for (int i = 0; i <= 400; ++i) {
        const double s = i / 400.0;
        const Pose ps = lerp_pose(p0, p1, s);
        const Points xs = (1 - s) * x0 + s * x1;
        const int axis_points = kind == ShapeKind::Sphere ? 1 : 201;
        for (int a = 0; a < axis_points; ++a) {
          const double y = axis_points == 1 ? 0.0 : -0.1 + 0.2 * a / (axis_points - 1);
          const Vec3 c = ps.apply(Vec3(0, y, 0));
          for (int f = 0; f < m.meshes[0].surface.rows(); ++f) {
            const auto& t = m.meshes[0].surface.row(f);
            const double dist = point_triangle_distance(c, xs.row(t(0)), xs.row(t(1)), xs.row(t(2)));
            least = std::min(least, dist);
            if (i == 0) start = std::min(start, dist);
          }
        }
      }
      // a step starts clear of the shape (the last step's check saw to it)
      if (start < 0.1 + sag + 1e-3) continue;
      const bool found = !detect_contacts(m, g, x0, x1, {p0}, {p1}, truth_opt).empty();
      if (least < 0.1 - 1e-3) {
        ++inside;
        CHECK(found);
      } else if (least > 0.1 + grown + 1e-3) {
        ++outside;
        CHECK_FALSE(found);
      }
    }
  }
  CHECK(inside > 50);  // both kinds of case do occur
  CHECK(outside > 50);
}
