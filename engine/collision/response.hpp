#pragma once
// Collision handling after integration and strain limiting (DESIGN.md sections 1 and 3, the paper's
// 3.2 and 4.2): detect contacts along the straight paths x0 -> x (and the obstacles' motion), add
// their constraints, re-project, until detection finds nothing; a rigid-impact-zone fail-safe when
// iterations run out; then an independent pass over the whole step counts what remains.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "engine/collision/bvh.hpp"
#include "engine/collision/convex.hpp"
#include "engine/projection/problem.hpp"
#include "engine/sim.hpp"
#include "engine/solvers/local.hpp"
#include "engine/solvers/solver.hpp"

namespace taut {

// What the collision stage did in one step (report.json "collisions").
struct CollisionReport {
  bool active = false;
  std::string solver;         // the response: sdp or iiz
  int detected = 0;           // contacts found, over all iterations
  int iterations = 0;         // detect/project iterations that found contacts (0: nothing to do)
  int remaining = 0;          // contacts an independent pass over the whole step finds afterwards
  int zones = 0;              // impact zones projected, over all iterations
  bool failsafe = false;      // rigid impact zones were used
  int failsafe_zones = 0;     // rigid zones at the end of the fail-safe
  int solver_iterations = 0;  // projection solver iterations, over all zones and iterations
  double ccd_s = 0;           // s: detection (including the final pass)
  double response_s = 0;      // s: projection and fail-safe
  std::string error;          // set when the step cannot go on (the stepper raises it)
  std::string message;        // detail (fail-safe, solver status)
};

// One side of a contact: a simulated vertex, or a point of an obstacle (a constant of the step).
struct ContactPoint {
  int vertex = -1;            // global vertex index, or -1
  Vec3 start = Vec3::Zero();  // obstacle point: where it is at the start and at the end of the step
  Vec3 end = Vec3::Zero();
};

// c(q) = n . sum_k w_k p_k >= gap, with the weights and normal fixed at the contact time.
struct Contact {
  enum class Kind { VertexFace, EdgeEdge, Plane } kind = Kind::VertexFace;
  std::array<ContactPoint, 4> p;  // VF: vertex, face corners; EE: a0 a1 b0 b1; plane: p[0] only
  std::array<double, 4> w{};      // VF: 1, -a1, -a2, -a3; EE: a0, a1, -a2, -a3; plane: 1
  Vec3 normal = Vec3::Zero();
  double gap = 0;     // m (a plane's offset)
  double t = 0;       // contact time in the step (planes: 0)
  int obstacle = -1;  // the obstacle involved, or -1 (cloth against cloth)
};

struct DetectOptions {
  double threshold = 0;  // m: pairs that come this close are contacts
  double gap = 0;        // m: the separation their constraints ask for
  bool self = true;
};

// Everything detection needs that does not change over a run.
struct CollisionGeometry {
  Tris tris;  // every mesh's surface, global vertex indices
  Edges edges;
  std::vector<char> pinned;
  struct Obstacle {
    bool convex = true;
    ConvexBody body;  // convex
    Tris tris;        // mesh: its triangles and edges
    Edges edges;
  };
  std::vector<Obstacle> obstacles;
};
CollisionGeometry collision_geometry(const Model& model);

// Contacts along x0 -> x1 with the obstacles moving from p0 to p1. Pairs whose simulated points
// are all pinned are left out (nothing can move them).
std::vector<Contact> detect_contacts(const Model& model, const CollisionGeometry& g, const Points& x0, const Points& x1,
                                     const std::vector<Pose>& p0, const std::vector<Pose>& p1,
                                     const DetectOptions& opt);

// The linear row of a contact (constant points folded into its bound).
LinearRow contact_row(const Contact& c);

class CollisionHandler {
 public:
  explicit CollisionHandler(const Model& model);
  // x0: positions at the start of the step; x: the end positions so far (after integration and
  // strain limiting), replaced by collision-free ones. Fills r.error when the step cannot go on.
  void handle(const Model& model, const Points& x0, Points& x, const std::vector<Pose>& p0, const std::vector<Pose>& p1,
              CollisionReport& r);

 private:
  // Both return whether x was replaced by a projection that meets every contact row (one that ran
  // out of passes may leave strain limits unmet).
  bool project_sdp(const Model& model, const Points& x0, const Points& target, const std::vector<Contact>& contacts,
                   Points& x, CollisionReport& r);
  bool project_iiz(const Model& model, const Points& target, const std::vector<Contact>& contacts, Points& x,
                   CollisionReport& r);
  bool failsafe(const Model& model, const Points& x0, Points& x, const std::vector<Pose>& p0,
                const std::vector<Pose>& p1, std::vector<Contact> contacts, CollisionReport& r);
  CollisionDef def_;
  CollisionGeometry geom_;
  std::unique_ptr<ProjectionSolver> solver_;
  SolverSettings settings_;
  LocalSettings local_;
  int level_ = 0;  // sdp: how much of the projection this step's iterations keep (see project_sdp)
  // sdp: the zones of this step's last projection, and the level they were solved at
  std::vector<char> zones_;
  int zones_level_ = -1;
};

}  // namespace taut
