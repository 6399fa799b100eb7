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
  double bend = 3e-5;      // N m, flexural rigidity (was 1e-5 at three times the weight: issue 22)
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

enum class StrainMode { Global, Local, Auto };

// How a material's strain limits are enforced (DESIGN.md section 2, the paper's 4.1 and 5.1).
struct StrainLimitingDef {
  bool enabled = true;                 // false: the limits are only measured
  std::string solver = "ipm";          // ipm, sdpa or narain
  StrainMode mode = StrainMode::Auto;  // issue 18: was global
  double aux_mass = 0.01;              // a triangle's auxiliary vertex: this fraction of its mass / 3
  double tolerance = 1e-8;             // solver tolerance (ipm, sdpa: relative residuals and gap)
  int max_iterations = 100;            // per solve (narain: CG iterations in all)
  int max_rounds = 10;                 // Kovalsky frame rounds
  double round_tolerance = 0;          // ipm: loose rounds to this tolerance (0: off; solver.hpp)
  // The projection's metric: "incremental" is M + dt^2 K (K the elastic Hessian at the step's
  // prediction, PSD-projected), "mass" the paper's Eq. 1, M alone. Solvers that take no metric
  // (narain) use M whatever this says, and the report says which applied.
  bool incremental_metric = true;
};

// Anisotropic limits of a woven cloth (issue 22): the stretch |F a| of the warp threads and |F b|
// of the weft threads (a the warp direction in the triangle's rest plane, b across it), and their
// shear |a^T S b|, S = sqrt(F^T F) the stretch tensor. For threads at their rest length sheared by
// an angle g, a^T S b = sin(g / 2).
struct AnisotropicLimits {
  Vec3 warp_direction{1.0, 0.0, 0.0};  // in the rest shape, projected onto each triangle's plane
  std::array<double, 2> warp{1.0, 1.0}, weft{1.0, 1.0};
  double shear = 0.0;
  bool operator==(const AnisotropicLimits&) const = default;
};

// The singular-value limits the anisotropic ones imply (never binding where they hold):
// sigma_min >= min(warp_lo, weft_lo) - shear and sigma_max <= sqrt(warp_hi^2 + weft_hi^2).
std::array<double, 2> anisotropic_envelope(const AnisotropicLimits& a);

struct MaterialDef {
  std::string name;
  MaterialKind kind = MaterialKind::Cloth;
  std::string preset;  // the measured fabric its cloth parameters start from (fabrics.hpp), or empty
  ClothParams cloth;
  SolidParams solid;
  DampingParams damping;
  // Strain limits [s_min, s_max] on the singular values of F: measured in every step's report and
  // enforced after integration (unless limiting.enabled is false). With `anisotropic` set these
  // are the envelope its limits imply (anisotropic_envelope), which bounds the singular values.
  std::optional<std::array<double, 2>> strain_limits;
  std::optional<AnisotropicLimits> anisotropic;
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

// Rigid obstacles (DESIGN.md section 3, the paper's 3.2): convex shapes tested with libccd, or
// triangle meshes tested with the same CCD as the cloth, or half-spaces (a floor, a tilted plane)
// tested exactly. They have infinite mass and move on a path.
enum class ShapeKind { Sphere, Box, Capsule, Hull, Mesh, Plane };

struct ShapeDef {
  ShapeKind kind = ShapeKind::Sphere;
  double radius = 0.1;       // m: sphere, capsule
  Vec3 size{0.2, 0.2, 0.2};  // m: box, full side lengths along the body axes
  double length = 0.5;       // m: capsule, distance between its two cap centres, along the body y axis
  FileMeshDef file;          // hull (the convex hull of the file's vertices) and mesh, in body coordinates
  // plane: the half-space {x : normal . x <= offset} is solid (world, at t = 0); in body coordinates
  // it is y <= 0, the body placed at offset * normal with its y axis along the normal
  Vec3 normal = Vec3::UnitY();
  double offset = 0;    // m
  bool ground = false;  // made by the scene's `ground` key: drawn as the ground, not as a shape
};

// Where an obstacle's body frame is: world = R * body + t.
struct Pose {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  Vec3 apply(const Vec3& p) const { return R * p + t; }
};

struct ObstacleDef {
  std::string name;
  ShapeDef shape;
  Vec3 position{0.0, 0.0, 0.0};  // m: the body origin at t = 0
  Vec3 axis = Vec3::UnitY();     // orientation at t = 0: this rotation of the body axes
  double angle = 0.0;            // rad
  // Motion when the scene's on_step does not set the pose: the origin moves at `velocity` and the
  // body turns at `angular_velocity` (rad/s, a world axis through the origin).
  Vec3 velocity{0.0, 0.0, 0.0};          // m/s
  Vec3 angular_velocity{0.0, 0.0, 0.0};  // rad/s
  // Coulomb friction coefficient of cloth against it; negative: the scene's collisions.friction
  double friction = -1;
};

// Collision handling (DESIGN.md section 3, the paper's 4.2). Present when the scene has a
// `collisions` table or any obstacle.
struct CollisionDef {
  // sdp (rows and determinant LMIs with the strain constraints), iiz (Harmon et al.) or iiz+sl
  // (iiz, then the strain stage, then detection again, alternated: ARCSim's order)
  std::string response = "sdp";
  double thickness = 1e-3;       // m: separation the response enforces; contacts are pairs closer than half of it
  bool self = true;              // cloth-cloth pairs (within and between meshes); obstacles are always tested
  int max_iterations = 30;       // detect/project iterations before the rigid-impact-zone fail-safe
  bool failsafe = true;          // after max_iterations: rigid impact zones (else the step fails)
  bool allow_remaining = false;  // a step that ends with contacts is an error unless this is set
  // sdp: project with the strain constraints too (the paper's one projection); false leaves them
  // to the strain stage and projects contacts with their determinants only
  bool with_strain = true;
  // iiz+sl: at most this many strain-stage passes within one collision stage, each followed by
  // detection and iiz again; the limits may stay broken after the last (the verdict says so)
  int alternations = 10;
  // record every detection pass of the step (report.json's collisions.passes): its time, the
  // contacts it found and the strain of the positions it examined; measuring that strain costs
  // one SVD per element per pass, so it is off unless asked for (taut bench collision sets it)
  bool trace = false;
  // Coulomb friction of cloth against obstacles that set none (0: frictionless, and no friction
  // pass at all where no obstacle sets one either)
  double friction = 0;
  // cloth layers resting on each other: each vertex's nearest face within 1.5 thicknesses at the
  // start of the step, when the vertex lies over it, is a contact row before the first detection
  // (detect.hpp, resting_contacts); false: only what detection finds along the step's paths
  bool resting = true;
};

struct NewtonSettings {
  int max_iterations = 50;
  // m/s: converged when the largest Newton update / dt is below this (IPC, Li et al. 2020, uses
  // 1e-2 scene lengths per second; this default is ten times stricter for a scene of about 1 m)
  double tolerance = 1e-3;
  // also converged when Newton's predicted decrease of the incremental potential, -g.d/2, is
  // below this fraction of it (nothing left to gain; see docs/scenes.md, "Newton")
  double decrease_tolerance = 1e-7;
  // true: each iteration first factorises the exact Hessian, and only where that is not positive
  // definite (compressed cloth buckling, far from the minimum) the per-element projected one.
  // Projection drops the negative curvature of compressed elements everywhere, which makes Newton
  // converge linearly on hanging and draped cloth (docs/scenes.md, "Newton"). false: always projected.
  bool exact_hessian = true;
  // true: reuse the last factorised Hessian within a step while the iterations it drives contract
  // (chord iterations, each a solve instead of a factorisation); false: factorise every iteration.
  // Off by default: it meets the tolerance and no more, where full Newton iterations overshoot it
  // by orders of magnitude, and the difference (mm on hanging_cloth) shows in snapshots and in the
  // stability matrix's convergence check (docs/scenes.md, "Newton").
  bool reuse_factor = false;
  // true: where a projected-Hessian step of full length decreases the potential at least 90% as
  // much as its slope predicts (the curvature along it far below the projected model's, as on
  // cloth sliding off a buckling saddle), try it twice, four times, ... as long, up to
  // kMaxExtrapolation times, while the potential keeps falling (docs/scenes.md, "Newton")
  bool extrapolate = true;
};

// Substeps (issue 17). A step starts as n substeps of dt / n when an obstacle moving into the
// cloth needs them (substeps.hpp: n from obstacle_travel); a step whose guarantees then do not hold
// (a stage fails, or its verdict breaks one) has each piece that broke split in two from its own
// start, down to dt / max or until budget_s (step.cpp), pins and scripted obstacles interpolated
// along the step; the next step starts again at the full dt.
struct SubstepSettings {
  bool enabled = true;
  int max = 64;  // the shortest piece is dt / max; one that fails there fails (or degrades) the step
  // per substep, no point of an obstacle moves further than this times the shortest edge of the
  // elements it may touch (0: no planned substeps, only retries)
  double obstacle_travel = 2.0;
  // s of wall time per step after which no finer retry starts (0: none). Machine-dependent: a
  // run with a budget is reproducible only on the same machine and load.
  double budget_s = 0;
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
  std::vector<ObstacleDef> obstacles;
  std::optional<CollisionDef> collisions;  // set by the loader when the scene has collisions or obstacles
  // A step whose verdict breaks a guarantee fails the run (StepError) instead of degrading it.
  bool strict = false;
  SubstepSettings substeps;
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
  Vec2 warp{1.0, 0.0};  // anisotropic materials: the unit warp direction in the rest frame of `rest`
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

struct ObstacleInfo {
  std::string name;
  ShapeDef shape;           // shape.file.mesh holds the imported mesh (hull, mesh)
  bool convex = true;       // sphere, box, capsule, hull: libccd; mesh: triangle CCD; plane: neither
  TriMesh body;             // body coordinates: the mesh itself (mesh, hull) or a tessellation for drawing
                            // (plane: a square under the cloth)
  double bound_radius = 0;  // m: every point of the shape is within this of the body origin (plane: of
                            // the part the cloth can reach at t = 0, the drawn square)
  Pose pose0;               // at t = 0
  Vec3 velocity = Vec3::Zero(), angular_velocity = Vec3::Zero();
  double friction = -1;  // ObstacleDef::friction
};

// The obstacle's pose at time t by its own motion (velocity, angular velocity).
Pose obstacle_pose(const ObstacleInfo& o, double t);

struct Model {
  // What the user should know about the model as built (run prints each as "taut: note: ..." and
  // keeps them in report.json), e.g. a thickness larger than the mesh's edges.
  std::vector<std::string> notes;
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
  std::vector<ObstacleInfo> obstacles;
  std::optional<CollisionDef> collisions;
  bool strict = false;
  SubstepSettings substeps;

  int num_vertices() const { return int(X.rows()); }
};

struct DefinitionError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// Builds the model; throws DefinitionError naming the offending definition.
Model build_model(const SimDef& def);

}  // namespace taut
