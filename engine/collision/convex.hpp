#pragma once
// Cloth triangles against convex rigid obstacles (sphere, box, capsule, convex hull), through libccd's
// GJK and EPA (DESIGN.md section 3). Everything is done in the obstacle's body frame, where the
// shape is fixed and the triangle's relative motion is bounded by a convex set (see convex.cpp).
#include <array>
#include <vector>

#include "engine/step/model.hpp"

namespace taut {

// A convex shape in body coordinates, described by its support function.
struct ConvexBody {
  ShapeKind kind = ShapeKind::Sphere;
  double radius = 0;         // sphere, capsule
  Vec3 half = Vec3::Zero();  // box half sides
  double half_length = 0;    // capsule: half the distance between its cap centres (along y)
  std::vector<Vec3> points;  // hull: the vertices whose convex hull is the shape
};
// Throws std::invalid_argument for a non-convex obstacle (a mesh).
ConvexBody convex_body(const ObstacleInfo& o);
// The shape's farthest point in direction `d` (any length, not zero): argmax over the shape of d . y.
Vec3 convex_support(const ConvexBody& b, const Vec3& d);

// A closed triangle mesh (body coordinates) that contains the shape and lies within `sagitta` of
// it: the final contact check's ground truth of its own (issue 17), run through the triangle CCD
// instead of libccd. Sphere and capsule: the drawing tessellation with its radius grown until
// every face's plane supports the shape (its sagitta: how far the mesh stands off the surface, at
// most `max_sagitta` where 512 slices reach it); box: its 12 triangles, exact; hull: the file's
// mesh when it is its own convex hull (every face's plane supports the vertices), exact.
// `available` is false for a hull whose file mesh is not convex: its check stays with libccd.
struct CircumscribedMesh {
  TriMesh mesh;
  double sagitta = 0;  // m
  bool available = false;
};
CircumscribedMesh circumscribed_mesh(const ObstacleInfo& o, double max_sagitta);

using Corners = std::array<Vec3, 3>;

// Whether a triangle moving linearly from `a0` to `a1` (world) may come within `margin` of the body
// moving from pose p0 to p1 during the step. Conservative: false only when libccd's GJK finds a
// separating direction between the shape and a convex set holding the whole relative motion.
bool convex_swept_hit(const ConvexBody& b, const Pose& p0, const Pose& p1, const Corners& a0, const Corners& a1,
                      double margin);

// The constraint that keeps a triangle off the shape: every corner x must satisfy normal . x >= offset
// (world, with the body at p1). The normal is the direction in which the triangle at the start
// (corners a0, body at p0) is farthest from the shape; the plane is the shape's supporting plane for
// it moved out by `margin`, so that a triangle whose corners satisfy it is at least `margin` away.
struct ConvexPlane {
  Vec3 normal = Vec3::UnitY();
  double offset = 0;
  double start_gap = 0;  // m: the start triangle's separation along that normal (negative: it penetrated)
};
ConvexPlane convex_plane(const ConvexBody& b, const Pose& p0, const Pose& p1, const Corners& a0, double margin);

// A bound on the distance between the straight path of a point seen from the body frame, and its
// true path when the body also turns from R0 to R1 about a point within `reach` of it.
double rotation_slack(const Mat3& R0, const Mat3& R1, double reach);

}  // namespace taut
