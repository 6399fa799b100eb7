#pragma once
// A contact: a pair that detection found (collision/detect.hpp), as the constraint the projection
// keeps (DESIGN.md section 3): c(q) = n . sum_k w_k p_k >= gap, with the weights and normal fixed
// at the contact time. Plain data; the problem builders are in contact_problem.hpp.
#include <array>

#include "engine/types.hpp"

namespace taut {

// One side of a contact: a simulated vertex, or a point of an obstacle (a constant of the step).
struct ContactPoint {
  int vertex = -1;            // global vertex index, or -1
  Vec3 start = Vec3::Zero();  // obstacle point: where it is at the start and at the end of the step
  Vec3 end = Vec3::Zero();
};

struct Contact {
  enum class Kind { VertexFace, EdgeEdge, Plane } kind = Kind::VertexFace;
  std::array<ContactPoint, 4> p;  // VF: vertex, face corners; EE: a0 a1 b0 b1; plane: p[0] only
  std::array<double, 4> w{};      // VF: 1, -a1, -a2, -a3; EE: a0, a1, -a2, -a3; plane: 1
  Vec3 normal = Vec3::Zero();
  double gap = 0;     // m (a plane's offset)
  double t = 0;       // contact time in the step (planes: 0)
  int obstacle = -1;  // the obstacle involved, or -1 (cloth against cloth)
};

}  // namespace taut
