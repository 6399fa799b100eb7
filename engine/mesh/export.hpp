#pragma once
// Surface meshes written as OBJ or PLY (ASCII) for other tools: one file holds several named
// meshes. Files are written to FILE.part and renamed, so a reader never sees half a file.
#include <string>
#include <vector>

#include "engine/types.hpp"

namespace taut {

struct ExportMesh {
  std::string name;
  Points x;  // vertices, in the order faces index them (from 0)
  Tris f;
};

enum class MeshFormat { Obj, Ply };

// OBJ: one `o NAME` group per mesh. PLY: one vertex and face list for all meshes, each mesh's
// name and vertex/face ranges in a `comment mesh ...` header line. Throws std::runtime_error
// naming the file when it cannot be written.
void write_meshes(const std::string& path, const std::vector<ExportMesh>& meshes, MeshFormat format);

}  // namespace taut
