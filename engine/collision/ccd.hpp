#pragma once
// Continuous collision detection for vertex-face and edge-edge pairs moving linearly over a step:
// x(t) = (1-t) x0 + t x1, t in [0,1]. Conservative: "no contact" is only answered when it is certain
// (floating-point error included); a contact may be reported that is not there. See docs/collisions.md.
#include <array>

#include "engine/types.hpp"

namespace taut {

struct CcdOptions {
  double thickness = 0;          // report when the distance gets within this (>= 0)
  double tolerance = 1e-9;       // stop subdividing when a box's image is this small, relative to the query's size
  double time_tolerance = 1e-6;  // the contact time is a lower bound within about this of the earliest contact box
  long max_boxes = 100000;       // then report a contact (conservatively) at the earliest time still open
};

struct CcdResult {
  bool hit = false;
  double t = 1;                   // earliest contact time, a lower bound
  std::array<double, 4> alpha{};  // VF: 1, a1, a2, a3 (q_i - sum a q_jkl); EE: a0, a1, a2, a3
  // unit; n . (side 1 - side 2) >= 0 at t = 0, or, for a pair found within the thickness and
  // still apart at t, the direction from side 2 to side 1 between their nearest points at t
  Vec3 normal = Vec3::Zero();
  long boxes = 0;  // boxes examined (cost)
};

// x0/x1: the four vertices at the start/end of the step, in the order
// VF: p, t0, t1, t2 (the point, then the triangle's corners); EE: a0, a1, b0, b1.
CcdResult vertex_face_ccd(const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1, const CcdOptions& opt = {});
CcdResult edge_edge_ccd(const std::array<Vec3, 4>& x0, const std::array<Vec3, 4>& x1, const CcdOptions& opt = {});

// Euclidean distances (degenerate triangles and segments included), for pairs that start close.
// The closest forms also give the weights of the nearest points: point-triangle w[0..2] on the
// corners a, b, c (w[3] = 0); segment-segment 1 - s, s on a0, a1 and 1 - t, t on b0, b1.
struct Closest {
  double distance = 0;
  std::array<double, 4> w{};
};
Closest point_triangle_closest(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);
Closest segment_segment_closest(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);
double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b);
double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);
double segment_segment_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);

}  // namespace taut
