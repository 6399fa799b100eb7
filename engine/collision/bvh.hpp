#pragma once
// Broad phase: a bounding volume hierarchy over swept AABBs (start and end positions of a step, inflated by the
// thickness), giving the vertex-face and edge-edge pairs that CCD (ccd.hpp) must look at.
#include <array>
#include <vector>

#include "engine/types.hpp"

namespace taut {

struct Aabb {
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
};
inline void grow(Aabb& b, const Vec3& p) {
  b.lo = b.lo.cwiseMin(p);
  b.hi = b.hi.cwiseMax(p);
}
// closed boxes: touching counts
inline bool overlap(const Aabb& a, const Aabb& b) {
  return a.lo.x() <= b.hi.x() && b.lo.x() <= a.hi.x() && a.lo.y() <= b.hi.y() && b.lo.y() <= a.hi.y() &&
         a.lo.z() <= b.hi.z() && b.lo.z() <= a.hi.z();
}

using Edges = std::vector<std::array<int, 2>>;  // (a, b) with a < b
Edges unique_edges(const Tris& tris);           // sorted

struct VfPair {
  int vertex, face;
};
struct EePair {
  int a, b;  // edge indices; in self-collision a < b
};
inline bool operator==(const VfPair& p, const VfPair& q) { return p.vertex == q.vertex && p.face == q.face; }
inline bool operator==(const EePair& p, const EePair& q) { return p.a == q.a && p.b == q.b; }

struct Candidates {
  std::vector<VfPair> vf;  // self: vertex and face of the mesh; obstacle: mesh vertex, obstacle face
  std::vector<VfPair> fv;  // obstacle only: obstacle vertex, mesh face
  std::vector<EePair> ee;  // self: two mesh edges; obstacle: mesh edge, obstacle edge
};

// Which face owns each vertex and edge (the first that holds it; -1: none) and each face's three
// edges: what the candidate search needs of a mesh beyond its positions. It depends on the
// connectivity only, so a simulation computes it once (CollisionGeometry).
struct MeshTopology {
  std::vector<int> vertex_owner, edge_owner;
  std::vector<std::array<int, 3>> face_edges;          // indices into the mesh's edges (-1: not among them)
  bool orphan_vertices = false, orphan_edges = false;  // some vertex or edge is in no face
};
MeshTopology mesh_topology(int num_vertices, const Tris& tris, const Edges& edges);

// a mesh moving from x0 to x1 over the step
struct SweptMesh {
  const Points& x0;
  const Points& x1;
  const Tris& tris;
  const Edges& edges;
  const MeshTopology* topology = nullptr;  // of x0.rows() vertices, tris and edges; null: computed per call
};

// Bounding volume hierarchy over boxes: median split on the widest axis of the centres, small leaves.
struct Bvh {
  struct Node {
    Aabb box;
    int left = -1, right = -1;  // children; -1 for a leaf
    int first = 0, count = 0;   // leaf: items order[first, first + count)
  };
  std::vector<Aabb> items;
  std::vector<int> order;
  std::vector<Node> nodes;

  explicit Bvh(std::vector<Aabb> boxes);
  bool leaf(int node) const { return nodes[size_t(node)].left < 0; }
  template <class F>
  void query(const Aabb& b, F&& hit) const {  // hit(item) for every item whose box overlaps b
    if (nodes.empty()) return;
    int stack[128], n = 0;
    stack[n++] = 0;
    while (n) {
      const Node& nd = nodes[stack[--n]];
      if (!overlap(nd.box, b)) continue;
      if (nd.left < 0) {
        for (int i = nd.first; i < nd.first + nd.count; ++i)
          if (overlap(items[order[i]], b)) hit(order[i]);
      } else {
        stack[n++] = nd.left;
        stack[n++] = nd.right;
      }
    }
  }

 private:
  int build(int first, int count, int depth);
};

// swept boxes of a mesh's vertices, edges and triangles, each inflated by the thickness
std::vector<Aabb> vertex_boxes(const SweptMesh& m, double thickness);
std::vector<Aabb> edge_boxes(const SweptMesh& m, double thickness);
std::vector<Aabb> face_boxes(const SweptMesh& m, double thickness);

// Self-collision: VF pairs whose face does not hold the vertex, EE pairs sharing no vertex, each once. Sorted.
Candidates self_candidates(const SweptMesh& m, double thickness);
// Mesh against an obstacle mesh: vf (mesh vertex, obstacle face), fv (obstacle vertex, mesh face), ee. Sorted.
Candidates obstacle_candidates(const SweptMesh& m, const SweptMesh& obstacle, double thickness);
// The same sets by testing every pair (for tests and tiny meshes).
Candidates self_candidates_brute(const SweptMesh& m, double thickness);
Candidates obstacle_candidates_brute(const SweptMesh& m, const SweptMesh& obstacle, double thickness);

}  // namespace taut
