#pragma once
// Plain definitions of a simulation (what a scene describes), with defaults and units, and the
// constant Model built from them once. The engine validates a definition when it builds the model;
// the scene loader validates it earlier, with file and line.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/dynamics/energies.hpp"
#include "engine/mesh/generators.hpp"
#include "engine/types.hpp"

namespace taut {

enum class MaterialKind { Cloth, Solid };

struct ClothParams {
  double density = 0.1;    // kg/m^2 (cotton is about 0.1 to 0.3)
  double stretch = 500.0;  // N/m, Green-strain modulus along the two material axes
  double shear = 50.0;     // N/m
  double bend = 1e-5;      // N m
};

struct SolidParams {
  double density = 1000.0;  // kg/m^3
  double young = 2e5;       // Pa
  double poisson = 0.4;     // dimensionless, in [0, 0.5)
};

struct DampingParams {
  double mass = 0.0;       // 1/s: force -mass * m * v
  double stiffness = 0.0;  // s: force -stiffness * K(x0) * v (K the elastic Hessian at step start)
};

enum class StrainMode { Global, Local };

// How a material's strain limits are enforced (DESIGN.md section 2, the paper's 4.1 and 5.1).
struct StrainLimitingDef {
  bool enabled = true;         // false: the limits are only measured
  std::string solver = "ipm";  // ipm, sdpa or narain
  StrainMode mode = StrainMode::Global;
  double aux_mass = 0.01;    // a triangle's auxiliary vertex: this fraction of its mass / 3
  double tolerance = 1e-8;   // solver tolerance (ipm, sdpa: relative residuals and gap)
  int max_iterations = 100;  // per solve (narain: CG iterations in all)
  int max_rounds = 10;       // Kovalsky frame rounds
};

struct MaterialDef {
  std::string name;
  MaterialKind kind = MaterialKind::Cloth;
  ClothParams cloth;
  SolidParams solid;
  DampingParams damping;
  // Strain limits [s_min, s_max] on the singular values of F: measured in every step's report and
  // enforced after integration (unless limiting.enabled is false).
  std::optional<std::array<double, 2>> strain_limits;
  StrainLimitingDef limiting;
};

enum class MeshSource { Grid, Box, File };

// A cloth read from a mesh file (engine/mesh/import.hpp), placed by x * scale + translate.
struct FileMeshDef {
  std::string path;  // as given to the importer (the scene loader resolves it against the scene's directory)
  double scale = 1.0;
  Vec3 translate{0.0, 0.0, 0.0};  // m
  // The imported mesh, already scaled and translated: whoever reads the definition fills it (so that
  // the file is read once and its errors name the scene line); build_model imports it when empty.
  TriMesh mesh;
};

struct MeshDef {
  std::string name;
  MeshSource source = MeshSource::Grid;
  GridDef grid;
  BoxDef box;
  FileMeshDef file;
  int material = 0;  // index into SimDef::materials
};

struct PinDef {
  std::string name;
  int mesh = 0;
  std::vector<int> vertices;  // indices local to the mesh
};

// Glue (the paper's Eq. 13): d_min <= n . (x_a - x_b) <= d_max for two vertices of one mesh,
// enforced by the strain projection (so the mesh's material needs strain limits).
struct GlueDef {
  int mesh = 0;
  int a = 0, b = 0;  // vertex indices local to the mesh
  Vec3 normal = Vec3::UnitZ();
  double d_min = 0, d_max = 0;  // m
};

struct NewtonSettings {
  int max_iterations = 50;
  // m/s: converged when the largest Newton update / dt is below this (IPC, Li et al. 2020, uses
  // 1e-2 scene lengths per second; this default is ten times stricter for a scene of about 1 m)
  double tolerance = 1e-3;
  // also converged when Newton's predicted decrease of the incremental potential, -g.d/2, is
  // below this fraction of it (nothing left to gain; see docs/scenes.md, "Newton")
  double decrease_tolerance = 1e-7;
};

struct SimDef {
  double dt = 1.0 / 100.0;  // s
  int steps = 200;
  Vec3 gravity{0.0, -9.81, 0.0};  // m/s^2
  NewtonSettings newton;
  std::vector<MaterialDef> materials;
  std::vector<MeshDef> meshes;
  std::vector<PinDef> pins;
  std::vector<GlueDef> glue;
};

int mesh_vertex_count(const MeshDef& m);
// Initial positions of a mesh's vertices, in its own vertex order.
Points mesh_positions(const MeshDef& m);
// Imports `d.path` into `d.mesh` (scaled, translated); throws MeshImportError.
void load_file_mesh(FileMeshDef& d);

struct MeshInfo {
  std::string name;
  MaterialKind kind;
  int material;
  int first_vertex, num_vertices;
  Tris surface;                   // global vertex indices: the cloth, or a solid's boundary
  std::vector<int> face_element;  // per surface face: index into Model::tris or Model::tets
};

struct TriElement {
  std::array<int, 3> v;
  TriRest rest;
  int material;
  int mesh;
};

struct TetElement {
  std::array<int, 4> v;
  TetRest rest;
  int material;
  int mesh;
};

struct PinGroup {
  std::string name;
  std::vector<int> vertices;  // global
  Points rest;                // positions at t = 0, one row per pinned vertex
};

struct Model {
  double dt;
  int steps;
  Vec3 gravity;
  NewtonSettings newton;
  std::vector<MaterialDef> materials;
  std::vector<MembraneParams> membrane;   // per material (cloth)
  std::vector<NeoHookeanParams> elastic;  // per material (solid)
  Points X;                               // initial positions
  Eigen::VectorXd mass;                   // kg per vertex, lumped
  std::vector<MeshInfo> meshes;
  std::vector<TriElement> tris;
  std::vector<TetElement> tets;
  std::vector<Hinge> hinges;
  std::vector<PinGroup> pins;
  std::vector<char> pinned;   // per vertex
  std::vector<GlueDef> glue;  // vertex indices local to their mesh, unit normals
  bool stiffness_damping = false;

  int num_vertices() const { return int(X.rows()); }
};

struct DefinitionError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// Builds the model; throws DefinitionError naming the offending definition.
Model build_model(const SimDef& def);

}  // namespace taut
