#include "engine/collision/convex.hpp"

#include <ccd/ccd.h>

#include "engine/collision/ccd.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace taut {

ConvexBody convex_body(const ObstacleInfo& o) {
  ConvexBody b;
  b.kind = o.shape.kind;
  switch (o.shape.kind) {
    case ShapeKind::Sphere:
      b.radius = o.shape.radius;
      break;
    case ShapeKind::Capsule:
      b.radius = o.shape.radius;
      b.half_length = o.shape.length / 2;
      break;
    case ShapeKind::Box:
      b.half = o.shape.size / 2;
      break;
    case ShapeKind::Hull:
      for (int i = 0; i < o.body.x.rows(); ++i) b.points.push_back(o.body.x.row(i).transpose());
      break;
    case ShapeKind::Mesh:
      throw std::invalid_argument("obstacle '" + o.name + "' is a mesh, not a convex shape");
    case ShapeKind::Plane:
      throw std::invalid_argument("obstacle '" + o.name + "' is a half-space, tested exactly, not through libccd");
  }
  return b;
}

Vec3 convex_support(const ConvexBody& b, const Vec3& d) {
  const double len = d.norm();
  const Vec3 u = len > 0 ? Vec3(d / len) : Vec3::UnitY();
  switch (b.kind) {
    case ShapeKind::Sphere:
      return b.radius * u;
    case ShapeKind::Capsule:
      return b.radius * u + Vec3(0, u.y() >= 0 ? b.half_length : -b.half_length, 0);
    case ShapeKind::Box:
      return {u.x() >= 0 ? b.half.x() : -b.half.x(), u.y() >= 0 ? b.half.y() : -b.half.y(),
              u.z() >= 0 ? b.half.z() : -b.half.z()};
    case ShapeKind::Plane:  // never a ConvexBody (convex_body refuses it)
      return Vec3::Zero();
    case ShapeKind::Hull:
    case ShapeKind::Mesh: {
      Vec3 best = b.points.front();
      double hb = best.dot(d);
      for (const Vec3& p : b.points)
        if (p.dot(d) > hb) hb = p.dot(d), best = p;
      return best;
    }
  }
  return Vec3::Zero();
}

namespace {

// How far inside the shape's supporting plane the least supporting face of `m` lies (<= 0: every
// face's plane supports the shape, so the closed mesh contains it).
double worst_face(const ConvexBody& b, const TriMesh& m) {
  double worst = -INFINITY;
  for (int f = 0; f < m.f.rows(); ++f) {
    const Vec3 a = m.x.row(m.f(f, 0)), c = m.x.row(m.f(f, 1)), d = m.x.row(m.f(f, 2));
    const Vec3 n = (c - a).cross(d - a);
    if (!(n.norm() > 0)) continue;
    const Vec3 u = n.normalized();
    worst = std::max(worst, u.dot(convex_support(b, u)) - u.dot(a));
  }
  return worst;
}

}  // namespace

CircumscribedMesh circumscribed_mesh(const ObstacleInfo& o, double max_sagitta) {
  CircumscribedMesh out;
  const ConvexBody b = convex_body(o);
  switch (o.shape.kind) {
    case ShapeKind::Box:
      out.mesh = make_box_surface(o.shape.size);
      out.available = true;
      return out;
    case ShapeKind::Hull: {
      const double scale = o.bound_radius > 0 ? o.bound_radius : 1.0;
      out.mesh = o.body;
      out.available = worst_face(b, out.mesh) <= 1e-12 * scale;
      return out;
    }
    case ShapeKind::Sphere:
    case ShapeKind::Capsule: {
      const double r = o.shape.radius, len = o.shape.kind == ShapeKind::Capsule ? o.shape.length : 0.0;
      // A triangle of a cell of angle pi / stacks spans about sqrt(2) pi / slices (its diagonal),
      // and its plane stands about r theta^2 / 2 inside for a half-angle theta: start there and
      // refine until the grown mesh is within max_sagitta (or 512 slices).
      const double want = std::max(max_sagitta, 1e-12 * r);
      int slices = std::clamp(int(std::ceil(M_PI * std::sqrt(r / want))), 16, 512);
      for (;;) {
        double R = r;
        for (int k = 0; k < 60; ++k) {
          out.mesh = make_capsule(R, len, slices, std::max(8, slices / 2));
          const double deficit = worst_face(b, out.mesh);
          if (deficit <= 0) break;
          R += deficit * 1.01 + 1e-15 * r;
        }
        out.sagitta = R - r;
        out.available = worst_face(b, out.mesh) <= 0;
        if (out.sagitta <= want || slices >= 512) return out;
        slices = std::min(512, int(slices * 1.25) + 1);
      }
    }
    case ShapeKind::Mesh:
    case ShapeKind::Plane:
      break;
  }
  return out;
}

double rotation_slack(const Mat3& R0, const Mat3& R1, double reach) {
  // The body-frame path R(s)^T w of a point w (relative to the body origin) is an arc of angle
  // theta; it stays within the sagitta reach (1 - cos(theta / 2)) of its chord (theta <= pi).
  const double c = std::clamp(((R0.transpose() * R1).trace() - 1) / 2, -1.0, 1.0);
  const double theta = std::acos(c);
  return reach * (1 - std::cos(theta / 2)) * (1 + 1e-12) + 1e-15 * reach;
}

namespace {

// libccd objects: a set of points grown by a ball (the triangle's relative motion), and the shape.
struct PointSet {
  const Vec3* p;
  int n;
  double inflate;
};

void support_points(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* s = static_cast<const PointSet*>(obj);
  const Vec3 d(dir->v[0], dir->v[1], dir->v[2]);
  int best = 0;
  for (int i = 1; i < s->n; ++i)
    if (s->p[i].dot(d) > s->p[best].dot(d)) best = i;
  const double len = d.norm();
  const Vec3 v = s->p[best] + (len > 0 ? Vec3(s->inflate * d / len) : Vec3::Zero());
  for (int k = 0; k < 3; ++k) out->v[k] = v[k];
}

void center_points(const void* obj, ccd_vec3_t* out) {
  const auto* s = static_cast<const PointSet*>(obj);
  Vec3 c = Vec3::Zero();
  for (int i = 0; i < s->n; ++i) c += s->p[i];
  c /= s->n;
  for (int k = 0; k < 3; ++k) out->v[k] = c[k];
}

void support_shape(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const Vec3 v = convex_support(*static_cast<const ConvexBody*>(obj), Vec3(dir->v[0], dir->v[1], dir->v[2]));
  for (int k = 0; k < 3; ++k) out->v[k] = v[k];
}

void center_shape(const void* obj, ccd_vec3_t* out) {
  const auto* b = static_cast<const ConvexBody*>(obj);
  Vec3 c = Vec3::Zero();
  if (b->kind == ShapeKind::Hull) {
    for (const Vec3& p : b->points) c += p;
    c /= double(b->points.size());
  }
  for (int k = 0; k < 3; ++k) out->v[k] = c[k];
}

ccd_t make_ccd(double scale) {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = support_points;
  ccd.support2 = support_shape;
  ccd.center1 = center_points;
  ccd.center2 = center_shape;
  // GJK answers "no intersection" when it runs out of iterations, which would not be
  // conservative; it converges in a few tens on these shapes, so the cap is never the answer
  ccd.max_iterations = 1000;
  ccd.epa_tolerance = 1e-6 * scale;
  ccd.mpr_tolerance = 1e-9 * scale;
  ccd.dist_tolerance = 1e-9 * scale;
  return ccd;
}

Vec3 to_body(const Pose& p, const Vec3& x) { return p.R.transpose() * (x - p.t); }

// min over the corners of n . y minus the shape's support in n: the separation along n
double gap_along(const ConvexBody& b, const Vec3& n, const Vec3* y, int count) {
  double lo = INFINITY;
  for (int i = 0; i < count; ++i) lo = std::min(lo, n.dot(y[i]));
  return lo - n.dot(convex_support(b, n));
}

}  // namespace

bool convex_swept_hit(const ConvexBody& b, const Pose& p0, const Pose& p1, const Corners& a0, const Corners& a1,
                      double margin) {
  // Seen from the body, a corner moves from R0^T w0 to R1^T w1 (w = x - t). Its true path
  // R(s)^T ((1-s) w0 + s w1) stays within the rotation slack of the hull of the start, end and
  // cross points R1^T w0, R0^T w1 (each arc R(s)^T w within its sagitta of its chord).
  std::array<Vec3, 12> y;
  double reach = 0;
  for (int k = 0; k < 3; ++k) {
    const Vec3 w0 = a0[k] - p0.t, w1 = a1[k] - p1.t;
    y[4 * k + 0] = p0.R.transpose() * w0;
    y[4 * k + 1] = p1.R.transpose() * w1;
    y[4 * k + 2] = p1.R.transpose() * w0;
    y[4 * k + 3] = p0.R.transpose() * w1;
    reach = std::max({reach, w0.norm(), w1.norm()});
  }
  const bool turns = !(p0.R.array() == p1.R.array()).all();
  const PointSet set{y.data(), turns ? 12 : 8, margin + (turns ? rotation_slack(p0.R, p1.R, reach) : 0.0)};
  double scale = margin;
  for (const Vec3& v : y) scale = std::max(scale, v.cwiseAbs().maxCoeff());
  const ccd_t ccd = make_ccd(scale);
  if (!turns) {  // the cross points equal the start and end points
    std::array<Vec3, 6> z{y[0], y[1], y[4], y[5], y[8], y[9]};
    const PointSet s2{z.data(), 6, set.inflate};
    return ccdGJKIntersect(&s2, &b, &ccd) != 0;
  }
  return ccdGJKIntersect(&set, &b, &ccd) != 0;
}

ConvexPlane convex_plane(const ConvexBody& b, const Pose& p0, const Pose& p1, const Corners& a0, double margin) {
  std::array<Vec3, 3> y;
  for (int k = 0; k < 3; ++k) y[k] = to_body(p0, a0[k]);
  const Vec3 c = (y[0] + y[1] + y[2]) / 3;
  // The best normal maximises the separation min_k n.y_k - h(n). Growing the triangle by a ball
  // large enough to swallow a point of the shape makes them overlap; EPA's penetration direction
  // of the grown triangle is that normal (the ball adds the same amount in every direction).
  const Vec3 s = convex_support(b, c);
  double grow = margin;
  for (const Vec3& v : y) grow = std::max(grow, (v - s).norm());
  grow *= 1.01;
  const PointSet set{y.data(), 3, grow};
  double scale = grow;
  for (const Vec3& v : y) scale = std::max(scale, v.cwiseAbs().maxCoeff());
  ccd_t ccd = make_ccd(scale);
  ccd.max_iterations = 200;
  ccd_real_t depth = 0;
  ccd_vec3_t dir, pos;
  Vec3 n = Vec3::Zero();
  if (ccdGJKPenetration(&set, &b, &ccd, &depth, &dir, &pos) == 0) n = Vec3(dir.v[0], dir.v[1], dir.v[2]);
  // fall back on the direction from the shape's centre to the triangle's centroid
  ccd_vec3_t cs;
  center_shape(&b, &cs);
  const Vec3 fallback = c - Vec3(cs.v[0], cs.v[1], cs.v[2]);
  // More candidates, each a plane that separates where it can: EPA's direction is only as exact as
  // its tolerance at the scale of the shapes, and for a box a normal tilted by a few hundredths
  // puts the supporting plane through a far corner (a triangle resting 1 mm above the middle of
  // a 1 m box got a plane 7 cm above it, and the response threw it up that far). The triangle's
  // own normal, the box's face normals and, for spheres and capsules, the direction from their
  // core to the triangle's closest point are exact in the cases EPA gets slightly wrong.
  std::vector<Vec3> cands = {Vec3(-n), n, fallback};
  const Vec3 tn = (y[1] - y[0]).cross(y[2] - y[0]);
  cands.push_back(tn);
  cands.push_back(-tn);
  if (b.kind == ShapeKind::Box)
    for (int a = 0; a < 3; ++a) {
      cands.push_back(Vec3::Unit(a));
      cands.push_back(-Vec3::Unit(a));
    }
  if (b.kind == ShapeKind::Sphere || b.kind == ShapeKind::Capsule)
    for (const double t : {-1.0, 0.0, 1.0}) {
      const Vec3 q(0, t * b.half_length, 0);
      const Closest cl = point_triangle_closest(q, y[0], y[1], y[2]);
      cands.push_back(cl.w[0] * y[0] + cl.w[1] * y[1] + cl.w[2] * y[2] - q);
    }
  ConvexPlane out;
  double best = -INFINITY;
  for (const Vec3& cand : cands) {
    if (!(cand.norm() > 0) || !cand.allFinite()) continue;
    const Vec3 u = cand.normalized();
    const double g = gap_along(b, u, y.data(), 3);
    if (g > best) best = g, out.normal = u;
  }
  out.start_gap = best;
  // body frame at the end: n . y >= h(n) + margin, y = R1^T (x - t1)
  const double h = out.normal.dot(convex_support(b, out.normal));
  const Vec3 nw = p1.R * out.normal;
  out.offset = h + margin + nw.dot(p1.t);
  out.normal = nw;
  return out;
}

}  // namespace taut
