#include "engine/step/model.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "engine/mesh/import.hpp"
#include "engine/registry.hpp"

namespace taut {

int mesh_vertex_count(const MeshDef& m) {
  switch (m.source) {
    case MeshSource::Grid:
      return grid_vertex_count(m.grid);
    case MeshSource::Box:
      return box_vertex_count(m.box);
    case MeshSource::File:
      return int(m.file.mesh.x.rows());
  }
  return 0;
}

Points mesh_positions(const MeshDef& m) {
  switch (m.source) {
    case MeshSource::Grid:
      return make_grid(m.grid).x;
    case MeshSource::Box:
      return make_box(m.box).x;
    case MeshSource::File:
      return m.file.mesh.x;
  }
  return {};
}

void load_file_mesh(FileMeshDef& d) {
  d.mesh = import_mesh(d.path);
  d.mesh.x *= d.scale;
  d.mesh.x.rowwise() += d.translate.transpose();
}

std::array<double, 2> anisotropic_envelope(const AnisotropicLimits& a) {
  return {std::min(a.warp[0], a.weft[0]) - a.shear, std::hypot(a.warp[1], a.weft[1])};
}

namespace {

void check(bool ok, const std::string& what) {
  if (!ok) throw DefinitionError(what);
}

void check_material(const MaterialDef& m) {
  const std::string at = "material '" + m.name + "': ";
  if (m.kind == MaterialKind::Cloth) {
    check(m.cloth.density > 0, at + "density must be > 0");
    check(m.cloth.stretch >= 0 && m.cloth.shear >= 0 && m.cloth.bend >= 0, at + "stiffnesses must be >= 0");
  } else {
    check(m.solid.density > 0, at + "density must be > 0");
    check(m.solid.young > 0, at + "young must be > 0");
    check(m.solid.poisson >= 0 && m.solid.poisson < 0.5, at + "poisson must be in [0, 0.5)");
  }
  check(m.damping.mass >= 0 && m.damping.stiffness >= 0, at + "damping must be >= 0");
  if (m.anisotropic) {
    const AnisotropicLimits& a = *m.anisotropic;
    check(m.kind == MaterialKind::Cloth, at + "anisotropic strain_limits (warp, weft, shear) are for cloth");
    for (const auto& [name, lim] : {std::pair{"warp", a.warp}, std::pair{"weft", a.weft}})
      check(lim[0] > 0 && lim[0] <= 1 && lim[1] >= 1 && std::isfinite(lim[1]),
            at + "strain_limits." + name + " must satisfy 0 < lo <= 1 <= hi");
    check(a.shear >= 0 && a.shear < std::min(a.warp[0], a.weft[0]),
          at + "strain_limits.shear must be >= 0 and below the warp and weft lower limits (else an element could "
               "collapse)");
    check(a.warp_direction.allFinite() && a.warp_direction.norm() > 0,
          at + "strain_limits.warp_direction must be a nonzero vector");
    const StrainSolverEntry* solver = find_strain_solver(m.limiting.solver);
    check(solver == nullptr || solver->anisotropic,
          at + "anisotropic strain_limits need solver ipm or sdpa, not '" + m.limiting.solver + "'");
  }
  if (m.strain_limits) {
    const auto [lo, hi] = *m.strain_limits;
    check(m.anisotropic || (lo > 0 && lo <= 1 && hi >= 1), at + "strain_limits must satisfy 0 < s_min <= 1 <= s_max");
  }
  const StrainLimitingDef& l = m.limiting;
  check(find_strain_solver(l.solver) != nullptr, at + "unknown strain solver '" + l.solver + "'");
  check(l.aux_mass > 0 && std::isfinite(l.aux_mass), at + "strain aux_mass must be > 0");
  check(l.tolerance > 0 && l.tolerance < 1, at + "strain tolerance must be in (0, 1)");
  check(l.max_iterations >= 1 && l.max_rounds >= 1, at + "strain max_iterations and max_rounds must be >= 1");
  check(l.round_tolerance >= 0 && l.round_tolerance < 1, at + "strain round_tolerance must be in [0, 1)");
}

void add_hinges(Model& model, const Tris& f, double bend) {
  // interior edges: the two triangles on each side and their opposite vertices
  std::map<std::pair<int, int>, std::pair<int, int>> edges;  // (min, max) -> (first opposite, second)
  for (int t = 0; t < f.rows(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = f(t, k), b = f(t, (k + 1) % 3), c = f(t, (k + 2) % 3);
      auto [it, fresh] = edges.try_emplace({std::min(a, b), std::max(a, b)}, c, -1);
      if (!fresh) it->second.second = c;
    }
  for (const auto& [e, opp] : edges) {
    if (opp.second < 0) continue;
    Hinge h;
    const auto& X = model.X;
    if (!make_hinge(X.row(e.first), X.row(e.second), X.row(opp.first), X.row(opp.second), bend, h)) continue;
    h.v = {e.first, e.second, opp.first, opp.second};
    model.hinges.push_back(h);
  }
}

// The thickness is the cloth's own (a physical property, 1 mm by default, like ARCSim's repulsion
// thickness), not a tolerance: it is not scaled with the scene. A pair that starts closer than the
// gap is a contact only when it comes within half its starting distance (docs/collisions.md), so a
// mesh finer than the thickness has no contacts at rest; but folded layers are then held a
// thickness apart, which on such a mesh is several edges. Say so, once, where that is the case.
void scale_notes(Model& model) {
  if (!model.collisions || !model.collisions->self || model.tris.empty()) return;
  double shortest = std::numeric_limits<double>::infinity();
  int mesh = -1;
  for (const TriElement& t : model.tris)
    for (int a = 0; a < 3; ++a) {
      const double len = (model.X.row(t.v[a]) - model.X.row(t.v[(a + 1) % 3])).norm();
      if (len < shortest) shortest = len, mesh = t.mesh;
    }
  const double h = model.collisions->thickness;
  if (!(h > shortest)) return;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "collisions.thickness %.3g m is more than the shortest edge of mesh '%s' (%.3g m): layers that "
                "fold onto each other are held %.3g m apart, %.1f of its edges; set collisions.thickness "
                "for this scale",
                h, model.meshes[size_t(mesh)].name.c_str(), shortest, h, h / shortest);
  model.notes.push_back(buf);
}

void add_obstacles(Model& model, const SimDef& def) {
  if (def.collisions) {
    const CollisionDef& c = *def.collisions;
    check(find_response(c.response) != nullptr, "collisions: response must be " + quoted_names(response_names()));
    check(c.thickness > 0 && std::isfinite(c.thickness), "collisions: thickness must be > 0");
    check(c.max_iterations >= 1, "collisions: max_iterations must be >= 1");
    check(c.alternations >= 1, "collisions: alternations must be >= 1");
    check(c.friction >= 0 && std::isfinite(c.friction), "collisions: friction must be >= 0");
    model.collisions = c;
  } else if (!def.obstacles.empty()) {
    model.collisions = CollisionDef{};
  }
  for (const ObstacleDef& od : def.obstacles) {
    const std::string at = "obstacle '" + od.name + "': ";
    for (const auto& o : model.obstacles) check(o.name != od.name, at + "a second obstacle of that name");
    check(od.position.allFinite() && od.velocity.allFinite() && od.angular_velocity.allFinite() &&
              std::isfinite(od.angle),
          at + "position, velocity and angular_velocity must be finite");
    check(od.axis.allFinite() && od.axis.norm() > 0, at + "axis must be a non-zero vector");
    ObstacleInfo o;
    o.name = od.name;
    o.shape = od.shape;
    o.velocity = od.velocity;
    o.angular_velocity = od.angular_velocity;
    check(std::isfinite(od.friction), at + "friction must be finite");
    o.friction = od.friction;
    o.pose0.R = Eigen::AngleAxisd(od.angle, od.axis.normalized()).toRotationMatrix();
    o.pose0.t = od.position;
    ShapeDef& sh = o.shape;
    switch (sh.kind) {
      case ShapeKind::Sphere:
        check(sh.radius > 0 && std::isfinite(sh.radius), at + "radius must be > 0");
        o.body = make_sphere(sh.radius);
        o.bound_radius = sh.radius;
        break;
      case ShapeKind::Capsule:
        check(sh.radius > 0 && std::isfinite(sh.radius), at + "radius must be > 0");
        check(sh.length >= 0 && std::isfinite(sh.length), at + "length must be >= 0");
        o.body = make_capsule(sh.radius, sh.length);
        o.bound_radius = sh.radius + sh.length / 2;
        break;
      case ShapeKind::Box:
        check(sh.size.allFinite() && (sh.size.array() > 0).all(), at + "size must be three numbers > 0");
        o.body = make_box_surface(sh.size);
        o.bound_radius = sh.size.norm() / 2;
        break;
      case ShapeKind::Hull:
      case ShapeKind::Mesh:
        if (sh.file.mesh.f.rows() == 0) {
          check(sh.file.scale > 0 && std::isfinite(sh.file.scale), at + "scale must be > 0");
          try {
            load_file_mesh(sh.file);
          } catch (const MeshImportError& e) {
            throw DefinitionError(at + e.what());
          }
        }
        o.body = sh.file.mesh;
        o.convex = sh.kind == ShapeKind::Hull;
        o.bound_radius = o.body.x.rowwise().norm().maxCoeff();
        break;
      case ShapeKind::Plane: {
        check(sh.normal.allFinite() && sh.normal.norm() > 0, at + "normal must be a non-zero vector");
        check(std::isfinite(sh.offset), at + "offset must be finite");
        check(od.position.isZero() && od.angle == 0.0,
              at + "a plane is placed by its normal and offset (position and rotation are not used)");
        sh.normal.normalize();
        o.convex = false;
        o.pose0.R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitY(), sh.normal).toRotationMatrix();
        o.pose0.t = sh.offset * sh.normal;
        // the square drawn for it: centred under the cloth, 3 times the cloth's reach from there
        Vec3 c = Vec3::Zero();
        double reach = 1e-3;
        if (model.X.rows() > 0) {
          c = 0.5 * (model.X.colwise().minCoeff() + model.X.colwise().maxCoeff()).transpose();
          reach = std::max(reach, (model.X.rowwise() - c.transpose()).rowwise().norm().maxCoeff());
        }
        const Vec3 foot = o.pose0.R.transpose() * (c - o.pose0.t);
        o.body = make_plane_square(Vec3(foot.x(), 0, foot.z()), 3 * reach);
        o.bound_radius = o.body.x.rowwise().norm().maxCoeff();
        break;
      }
    }
    model.obstacles.push_back(std::move(o));
  }
}

}  // namespace

// The model in the order its parts depend on each other (materials, meshes and their vertices,
// pins, glue, obstacles), each checked as it is built so that an error names its definition.
Model build_model(const SimDef& def) {
  check(def.dt > 0 && std::isfinite(def.dt), "dt must be > 0");
  check(def.steps >= 0, "steps must be >= 0");
  check(def.gravity.allFinite(), "gravity must be finite");
  check(def.newton.max_iterations >= 1 && def.newton.tolerance > 0 && def.newton.decrease_tolerance >= 0,
        "newton settings must be positive");
  check(!def.meshes.empty(), "a scene needs at least one mesh");

  Model model;
  model.dt = def.dt;
  model.steps = def.steps;
  model.gravity = def.gravity;
  model.newton = def.newton;
  model.strict = def.strict;
  check(def.substeps.max >= 1 && def.substeps.max <= 1024, "substeps.max must be in 1..1024");
  model.substeps = def.substeps;
  model.materials = def.materials;
  for (MaterialDef& m : model.materials) {
    check_material(m);
    // the envelope is what the singular-value checks and the base LMIs of each element see
    if (m.anisotropic) m.strain_limits = anisotropic_envelope(*m.anisotropic);
    model.membrane.push_back({m.cloth.stretch, m.cloth.shear});
    model.elastic.push_back(neo_hookean_from_young(m.solid.young, m.solid.poisson));
    if (m.damping.stiffness > 0) model.stiffness_damping = true;
  }

  // file meshes not yet imported (a definition built in code) are read here
  std::vector<MeshDef> meshes = def.meshes;
  for (auto& m : meshes)
    if (m.source == MeshSource::File && m.file.mesh.f.rows() == 0) {
      check(m.file.scale > 0 && std::isfinite(m.file.scale), "mesh '" + m.name + "': scale must be > 0");
      try {
        load_file_mesh(m.file);
      } catch (const MeshImportError& e) {
        throw DefinitionError("mesh '" + m.name + "': " + e.what());
      }
    }

  int total = 0;
  for (const auto& m : meshes) total += mesh_vertex_count(m);
  model.X.resize(total, 3);
  model.mass = Eigen::VectorXd::Zero(total);

  int offset = 0;
  for (size_t mi = 0; mi < meshes.size(); ++mi) {
    const MeshDef& md = meshes[mi];
    const std::string at = "mesh '" + md.name + "': ";
    check(md.material >= 0 && md.material < int(def.materials.size()), at + "unknown material");
    const MaterialDef& mat = def.materials[md.material];
    MeshInfo info;
    info.name = md.name;
    info.kind = mat.kind;
    info.material = md.material;
    info.first_vertex = offset;
    if (md.source == MeshSource::Grid || md.source == MeshSource::File) {
      check(mat.kind == MaterialKind::Cloth,
            at + (md.source == MeshSource::Grid ? "a grid needs a cloth material"
                                                : "a file mesh is cloth (tetrahedral import is not supported): "
                                                  "it needs a cloth material"));
      TriMesh tm = md.source == MeshSource::Grid ? make_grid(md.grid) : md.file.mesh;
      info.num_vertices = int(tm.x.rows());
      model.X.middleRows(offset, tm.x.rows()) = tm.x;
      tm.f.array() += offset;
      for (int t = 0; t < tm.f.rows(); ++t) {
        TriElement e;
        e.v = {tm.f(t, 0), tm.f(t, 1), tm.f(t, 2)};
        e.rest = triangle_rest(model.X.row(e.v[0]), model.X.row(e.v[1]), model.X.row(e.v[2]));
        check(e.rest.area > 0 && e.rest.Dm_inv.allFinite(), at + "degenerate triangle");
        e.material = md.material;
        e.mesh = int(mi);
        if (mat.anisotropic) {
          e.warp = rest_direction(model.X.row(e.v[0]), model.X.row(e.v[1]), model.X.row(e.v[2]),
                                  mat.anisotropic->warp_direction);
          check(e.warp.norm() > 0, at + "strain_limits.warp_direction is normal to triangle " + std::to_string(t + 1) +
                                       " of the mesh: it has no warp direction there");
        }
        for (int v : e.v) model.mass[v] += mat.cloth.density * e.rest.area / 3.0;
        info.face_element.push_back(int(model.tris.size()));
        model.tris.push_back(e);
      }
      if (mat.cloth.bend > 0) add_hinges(model, tm.f, mat.cloth.bend);
      info.surface = tm.f;
    } else {
      check(mat.kind == MaterialKind::Solid, at + "a box needs a solid material");
      TetMesh tm = make_box(md.box);
      info.num_vertices = int(tm.x.rows());
      model.X.middleRows(offset, tm.x.rows()) = tm.x;
      tm.t.array() += offset;
      const int first_tet = int(model.tets.size());
      for (int t = 0; t < tm.t.rows(); ++t) {
        TetElement e;
        e.v = {tm.t(t, 0), tm.t(t, 1), tm.t(t, 2), tm.t(t, 3)};
        e.rest = tet_rest(model.X.row(e.v[0]), model.X.row(e.v[1]), model.X.row(e.v[2]), model.X.row(e.v[3]));
        check(e.rest.volume > 0 && e.rest.Dm_inv.allFinite(), at + "degenerate or inverted tetrahedron");
        e.material = md.material;
        e.mesh = int(mi);
        for (int v : e.v) model.mass[v] += mat.solid.density * e.rest.volume / 4.0;
        model.tets.push_back(e);
      }
      info.surface = boundary_faces(tm.t, &info.face_element);
      for (int& e : info.face_element) e += first_tet;
    }
    offset += info.num_vertices;
    model.meshes.push_back(std::move(info));
  }

  model.pinned.assign(total, 0);
  for (const auto& p : def.pins) {
    const std::string at = "pin '" + p.name + "': ";
    check(p.mesh >= 0 && p.mesh < int(model.meshes.size()), at + "unknown mesh");
    const MeshInfo& mesh = model.meshes[p.mesh];
    PinGroup g;
    g.name = p.name;
    for (int v : p.vertices) {
      check(v >= 0 && v < mesh.num_vertices, at + "vertex " + std::to_string(v) + " is outside mesh '" + mesh.name +
                                                 "' (0.." + std::to_string(mesh.num_vertices - 1) + ")");
      const int gv = mesh.first_vertex + v;
      check(!model.pinned[gv], at + "vertex " + std::to_string(v) + " is pinned twice");
      model.pinned[gv] = 1;
      g.vertices.push_back(gv);
    }
    g.rest.resize(g.vertices.size(), 3);
    for (size_t i = 0; i < g.vertices.size(); ++i) g.rest.row(i) = model.X.row(g.vertices[i]);
    model.pins.push_back(std::move(g));
  }
  for (size_t k = 0; k < def.glue.size(); ++k) {
    GlueDef g = def.glue[k];
    const std::string at = "glue " + std::to_string(k + 1) + ": ";
    check(g.mesh >= 0 && g.mesh < int(model.meshes.size()), at + "unknown mesh");
    const MeshInfo& mesh = model.meshes[g.mesh];
    check(g.a >= 0 && g.a < mesh.num_vertices && g.b >= 0 && g.b < mesh.num_vertices && g.a != g.b,
          at + "needs two different vertices of mesh '" + mesh.name + "' (0.." + std::to_string(mesh.num_vertices - 1) +
              ")");
    check(g.normal.allFinite() && g.normal.norm() > 0, at + "normal must be a non-zero vector");
    check(std::isfinite(g.d_min) && std::isfinite(g.d_max) && g.d_min <= g.d_max,
          at + "range must be {d_min, d_max} with d_min <= d_max");
    const MaterialDef& mat = model.materials[mesh.material];
    check(mat.strain_limits && mat.limiting.enabled, at + "glue is enforced by the strain projection: mesh '" +
                                                         mesh.name +
                                                         "' needs strain_limits (and strain_limiting not false)");
    g.normal.normalize();
    model.glue.push_back(g);
  }
  add_obstacles(model, def);
  scale_notes(model);
  return model;
}

Pose obstacle_pose(const ObstacleInfo& o, double t) {
  Pose p;
  const double w = o.angular_velocity.norm();
  const Mat3 turn = w > 0 ? Mat3(Eigen::AngleAxisd(w * t, o.angular_velocity / w)) : Mat3::Identity();
  p.R = turn * o.pose0.R;
  p.t = o.pose0.t + t * o.velocity;
  return p;
}

}  // namespace taut
