#pragma once
// Contact detection over one step (DESIGN.md section 3, the paper's 3.2): candidate pairs from the
// swept boxes (bvh.hpp), continuous tests on each (ccd.hpp for triangles, convex.hpp for libccd's
// shapes), contacts as constraints the projection keeps (projection/contact.hpp).
#include <vector>

#include "engine/collision/bvh.hpp"
#include "engine/collision/convex.hpp"
#include "engine/projection/contact.hpp"
#include "engine/step/model.hpp"

namespace taut {

struct DetectOptions {
  double threshold = 0;  // m: pairs that come this close are contacts
  double gap = 0;        // m: the separation their constraints ask for
  bool self = true;
  // convex obstacles through their circumscribed meshes and the triangle CCD (CollisionGeometry::
  // Obstacle::check) instead of libccd: the final check's ground truth of its own
  bool ground_truth = false;
};

// Everything detection needs that does not change over a run.
struct CollisionGeometry {
  Tris tris;  // every mesh's surface, global vertex indices
  Edges edges;
  MeshTopology topology;  // of tris and edges over every model vertex
  std::vector<char> pinned;
  std::vector<int> surface_vertices;  // every vertex of `tris`, once (against half-spaces)
  struct Obstacle {
    bool convex = true;
    bool halfspace = false;  // a plane: body y <= 0 is solid, tested exactly (no libccd, no mesh)
    ConvexBody body;         // convex
    Tris tris;               // mesh: its triangles and edges
    Edges edges;
    MeshTopology topology;
    // convex: a closed mesh containing the shape within `sagitta` (convex.hpp), for ground truth
    bool has_check = false;
    TriMesh check;
    Edges check_edges;
    MeshTopology check_topology;
    double sagitta = 0;
    double check_inner = 0;  // m: the least distance from the body origin to a face's plane (> 0)
  };
  std::vector<Obstacle> obstacles;
};
CollisionGeometry collision_geometry(const Model& model);

// Contacts along x0 -> x1 with the obstacles moving from p0 to p1. Pairs whose simulated points
// are all pinned are left out (nothing can move them).
std::vector<Contact> detect_contacts(const Model& model, const CollisionGeometry& g, const Points& x0, const Points& x1,
                                     const std::vector<Pose>& p0, const std::vector<Pose>& p1,
                                     const DetectOptions& opt);

// Resting pairs of cloth layers: each movable vertex's nearest cloth face (not its own) closer
// than `within` at x0, where the vertex lies over the face (the direction between their nearest
// points within 10 degrees of the face's normal, so that neither neighbours in one sheet nor a
// layer's edge beside the other layer are held side-on), as a vertex-face contact at t = 0 with
// that direction, the nearest points' weights and the separation `gap`. The collision stage
// projects them before its first detection. Without them a layer resting on another sinks into
// the thickness along the step's straight paths, meets the lower layer's edges and vertices
// side-on, and those contacts' rows push it back: a sheet sliding on a held sheet lost up to 40%
// of its travel (docs/collisions.md).
std::vector<Contact> resting_contacts(const CollisionGeometry& g, const Points& x0, double within, double gap);

}  // namespace taut
