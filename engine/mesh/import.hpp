#pragma once
// Triangle meshes (cloth) read from OBJ, PLY, STL and glTF files through assimp, and checked for
// what the simulation needs: triangles only, an edge-manifold, consistently oriented surface
// without degenerate triangles.
#include <stdexcept>
#include <string>

#include "engine/mesh/generators.hpp"

namespace taut {

// One line: "FILE: what is wrong".
struct MeshImportError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Reads every mesh of the file (node transforms applied) into one triangle mesh. Vertices with
// identical positions are joined, across meshes too (STL stores three per facet); vertex indices
// follow the order in which the faces first use them. Units are those of the file.
// Throws MeshImportError for a missing or unreadable file, no faces, a face that is not a
// triangle, and whatever check_cloth_mesh rejects.
TriMesh import_mesh(const std::string& path);

// The checks import_mesh makes, on any triangle mesh; throws MeshImportError prefixed `what: `.
// - degenerate: a triangle with a repeated vertex or (numerically) zero area
// - non-manifold: an edge of more than two triangles, a vertex whose triangles do not form a
//   single fan (two sheets touching at a point), the same triangle twice
// - inconsistent orientation: two triangles that traverse a shared edge in the same direction
void check_cloth_mesh(const TriMesh& m, const std::string& what);

}  // namespace taut
