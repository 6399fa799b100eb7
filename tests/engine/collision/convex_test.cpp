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
