#pragma once
// Meshes written for other tools: OBJ or PLY surfaces (several named meshes per file), VTK
// unstructured grids with per-cell and per-point data and their ParaView time series (.vtu, .pvd),
// and PC2 point caches (Blender's Mesh Cache modifier). Positions keep full double precision
// (17 significant digits; PC2 is single precision by its format). Files are written to FILE.part
// and renamed, so a reader never sees half a file; a PC2 cache grows in place, its header's sample
// count written after the samples it counts.
#include <cstdint>
#include <string>
#include <utility>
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

// One VTK XML UnstructuredGrid (ASCII): points, cells of one VTK type each (5 triangle, 10
// tetrahedron), and named arrays per point and per cell.
struct VtuGrid {
  Points points;
  std::vector<std::vector<int>> cells;  // point indices
  std::vector<std::uint8_t> types;      // VTK cell type per cell
  struct Array {
    std::string name;
    int components = 1;
    bool integer = false;       // written as Int32
    std::vector<double> value;  // components per entry, entry after entry
  };
  std::vector<Array> point_data, cell_data;
};
constexpr std::uint8_t kVtkTriangle = 5, kVtkTetra = 10;
void write_vtu(const std::string& path, const VtuGrid& grid);
// A ParaView collection: each (time, file) as one time step; files relative to the .pvd's folder.
void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& steps);

// PC2 (POINTCACHE2): a 32-byte header (signature, version 1, point count, start frame, sample
// rate, sample count) and then, per sample, every point's x, y, z as little-endian float32.
// pc2_create writes the header with no samples; pc2_append adds one sample and then raises the
// count; pc2_truncate keeps the first `samples` (a resumed run). Each throws std::runtime_error
// naming the file.
void pc2_create(const std::string& path, int points, float start_frame = 0.0f, float sample_rate = 1.0f);
void pc2_append(const std::string& path, const Points& x);
void pc2_truncate(const std::string& path, int samples);

}  // namespace taut
