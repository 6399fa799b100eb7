#pragma once
// Procedural meshes: a rectangular cloth grid and a tetrahedral box.
#include <array>
#include <string>

#include "engine/types.hpp"

namespace taut {

enum class Plane { XY, XZ, YZ };

// A rectangle of `resolution[0] x resolution[1]` cells, each split into two triangles with
// alternating diagonals (so the sheet has no preferred shear direction).
// Vertex (i, j) has index j * (resolution[0] + 1) + i; i runs along the plane's first axis,
// j along its second, from the minimum corner.
struct GridDef {
  Vec2 size{1.0, 1.0};                    // m, along the plane's first and second axis
  std::array<int, 2> resolution{32, 32};  // cells
  Vec3 center{0.0, 0.0, 0.0};             // m
  Plane plane = Plane::XY;
};

// A box of `resolution` cells, each cube cut into six tetrahedra around its main diagonal.
// Vertex (i, j, k) has index (k * (ny + 1) + j) * (nx + 1) + i.
struct BoxDef {
  Vec3 size{1.0, 0.2, 0.2};                 // m
  std::array<int, 3> resolution{10, 2, 2};  // cells
  Vec3 center{0.0, 0.0, 0.0};               // m
};

struct TriMesh {
  Points x;
  Tris f;
};

struct TetMesh {
  Points x;
  Tets t;
};

// Closed surfaces centred at the origin, triangles counter-clockwise seen from outside (obstacles).
TriMesh make_sphere(double radius, int slices = 32, int stacks = 16);
// A capsule along y: two hemispheres of `radius` whose centres are `length` apart, and the cylinder between.
TriMesh make_capsule(double radius, double length, int slices = 32, int stacks = 16);
TriMesh make_box_surface(const Vec3& size);
// A square in the y = 0 plane around `center`, of half side `half`, facing +y (a plane obstacle's drawing).
TriMesh make_plane_square(const Vec3& center, double half);

int grid_vertex_count(const GridDef& d);
int box_vertex_count(const BoxDef& d);
TriMesh make_grid(const GridDef& d);
TetMesh make_box(const BoxDef& d);

// Faces of a tetrahedral mesh that belong to exactly one tetrahedron, oriented outwards.
// `owner[i]` receives the tetrahedron of face i.
Tris boundary_faces(const Tets& tets, std::vector<int>* owner = nullptr);

}  // namespace taut
