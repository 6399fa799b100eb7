#include "app/frame.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace taut {

namespace {

// Stretch of a cloth triangle along the rest x axis (u) or the axis across it in the triangle's
// rest plane (v): |F a| for the unit rest direction a. Where the rest x axis is nearly normal to
// the triangle (a sheet in the YZ plane), u is the rest y axis instead.
double triangle_stretch(const Model& model, const State& state, const TriElement& el, bool along_u) {
  const Vec3 X0 = model.X.row(el.v[0]), X1 = model.X.row(el.v[1]), X2 = model.X.row(el.v[2]);
  const Vec3 n = (X1 - X0).cross(X2 - X0).normalized();
  Vec2 a = rest_direction(X0, X1, X2, (Vec3::UnitX() - n.x() * n).norm() < 0.1 ? Vec3::UnitY() : Vec3::UnitX());
  if (!along_u) a = Vec2(-a.y(), a.x());  // n x a, in the rest frame
  const Mat32 F = triangle_F(state.x.row(el.v[0]), state.x.row(el.v[1]), state.x.row(el.v[2]), el.rest.Dm_inv);
  return (F * a).norm();
}

// The same for a tetrahedron: along the rest x (u) or y (v) axis.
double tet_stretch(const State& state, const TetElement& el, bool along_u) {
  const Mat3 F =
      tet_F(state.x.row(el.v[0]), state.x.row(el.v[1]), state.x.row(el.v[2]), state.x.row(el.v[3]), el.rest.Dm_inv);
  return (F * (along_u ? Vec3::UnitX() : Vec3::UnitY())).norm();
}

}  // namespace

std::vector<DrawMesh> draw_meshes(const Model& model, const State& state, const std::string& scalar,
                                  const std::vector<int>& contact_vertices) {
  auto touching = [&](int v) { return std::binary_search(contact_vertices.begin(), contact_vertices.end(), v); };
  std::vector<DrawMesh> out;
  const bool stretch = scalar == "stretch_u" || scalar == "stretch_v", along_u = scalar == "stretch_u";
  for (const MeshInfo& mesh : model.meshes) {
    DrawMesh d;
    d.xyz.resize(3 * mesh.num_vertices);
    for (int i = 0; i < mesh.num_vertices; ++i)
      for (int c = 0; c < 3; ++c) d.xyz[3 * i + c] = float(state.x(mesh.first_vertex + i, c));
    const bool cloth = mesh.kind == MaterialKind::Cloth;
    const auto& strain = cloth ? state.tri_strain : state.tet_strain;
    const Eigen::Index nf = mesh.surface.rows();
    d.tris.resize(3 * nf);
    d.strain.resize(nf, 1.0f);
    d.flipped.resize(nf, 0);
    for (Eigen::Index f = 0; f < nf; ++f) {
      for (int c = 0; c < 3; ++c) d.tris[3 * f + c] = mesh.surface(f, c) - mesh.first_vertex;
      const int e = mesh.face_element[f];
      // a woven cloth's threads: warp and weft for stretch u and v, the one furthest from 1 for strain
      const bool woven = cloth && model.materials[size_t(mesh.material)].anisotropic && e < int(strain.size());
      if (e < int(strain.size())) {
        const ElementStrain& es = strain[e];
        d.strain[f] = float(woven ? dominant_thread(es) : dominant_strain(es));
        d.flipped[f] = es.flipped;
      }
      if (stretch && woven)
        d.strain[f] = float(along_u ? strain[e].warp : strain[e].weft);
      else if (stretch)
        d.strain[f] = float(cloth ? triangle_stretch(model, state, model.tris[size_t(e)], along_u)
                                  : tet_stretch(state, model.tets[size_t(e)], along_u));
      else if (scalar == "shear")
        d.strain[f] = woven ? float(std::abs(strain[e].shear)) : 0.0f;
      else if (scalar == "contacts")
        d.strain[f] =
            touching(mesh.surface(f, 0)) || touching(mesh.surface(f, 1)) || touching(mesh.surface(f, 2)) ? 1.0f : 0.0f;
      else if (scalar == "speed")
        d.strain[f] = float((state.v.row(mesh.surface(f, 0)).norm() + state.v.row(mesh.surface(f, 1)).norm() +
                             state.v.row(mesh.surface(f, 2)).norm()) /
                            3.0);
    }
    out.push_back(std::move(d));
  }
  for (size_t i = 0; i < model.obstacles.size(); ++i) {
    const ObstacleInfo& o = model.obstacles[i];
    if (o.shape.ground) continue;  // the renderer's ground, at its height (frame_spec)
    const Pose& pose = i < state.obstacles.size() ? state.obstacles[i] : o.pose0;
    DrawMesh d;
    d.obstacle = true;
    d.xyz.resize(3 * o.body.x.rows());
    for (Eigen::Index v = 0; v < o.body.x.rows(); ++v) {
      const Vec3 p = pose.apply(o.body.x.row(v).transpose());
      for (int c = 0; c < 3; ++c) d.xyz[3 * v + c] = float(p[c]);
    }
    d.tris.resize(3 * o.body.f.rows());
    for (Eigen::Index f = 0; f < o.body.f.rows(); ++f)
      for (int c = 0; c < 3; ++c) d.tris[3 * f + c] = o.body.f(f, c);
    out.push_back(std::move(d));
  }
  return out;
}

void fit_scalar_range(FrameSpec& spec, const RenderDef& r, const std::vector<DrawMesh>& meshes) {
  if (r.scalar != "speed" || r.speed_range) return;
  float fastest = 0;
  for (const DrawMesh& m : meshes)
    if (!m.obstacle)
      for (float v : m.strain) fastest = std::max(fastest, v);
  spec.strain_lo = 0;
  spec.strain_hi = std::max(fastest, 1e-3f);  // at rest: a range the ticks can be drawn on
}

FrameSpec frame_spec(const Scene& scene, const Model& model) {
  const RenderDef& r = scene.render;
  FrameSpec spec;
  spec.width = r.width;
  spec.height = r.height;
  spec.wireframe = r.wireframe;
  spec.ground = r.ground;
  spec.scalar_label = r.scalar == "stretch_u"   ? "stretch u"
                      : r.scalar == "stretch_v" ? "stretch v"
                      : r.scalar == "speed"     ? "speed, m/s"
                      : r.scalar == "contacts"  ? "in contact"
                      : r.scalar == "shear"     ? "shear"
                                                : "strain";
  spec.sequential = r.scalar == "speed" || r.scalar == "contacts" || r.scalar == "shear";
  if (r.strain_range) {
    spec.strain_lo = float((*r.strain_range)[0]);
    spec.strain_hi = float((*r.strain_range)[1]);
  } else {
    for (const auto& m : model.materials)
      if (m.anisotropic) {  // the threads' limits, not the envelope
        spec.strain_lo = float(std::min(m.anisotropic->warp[0], m.anisotropic->weft[0]));
        spec.strain_hi = float(std::max(m.anisotropic->warp[1], m.anisotropic->weft[1]));
        break;
      } else if (m.strain_limits) {
        spec.strain_lo = float((*m.strain_limits)[0]);
        spec.strain_hi = float((*m.strain_limits)[1]);
        break;
      }
  }
  const Vec3 cloth_lo = model.X.colwise().minCoeff(), cloth_hi = model.X.colwise().maxCoeff();
  // below everything the initial state could swing down to (a hanging sheet drops by its size)
  double ground = cloth_lo.y() - 1.05 * std::max((cloth_hi - cloth_lo).maxCoeff(), 1e-3);
  // the camera frames the obstacles at t = 0 too, and the ground stays below them
  Vec3 lo = cloth_lo, hi = cloth_hi;
  for (const ObstacleInfo& o : model.obstacles) {
    if (o.shape.kind == ShapeKind::Plane) continue;  // its drawn square is only a backdrop
    Vec3 olo = Vec3::Constant(1e300), ohi = Vec3::Constant(-1e300);
    for (Eigen::Index v = 0; v < o.body.x.rows(); ++v) {
      const Vec3 p = o.pose0.apply(o.body.x.row(v).transpose());
      olo = olo.cwiseMin(p);
      ohi = ohi.cwiseMax(p);
    }
    if (o.body.x.rows() == 0) continue;
    lo = lo.cwiseMin(olo);
    hi = hi.cwiseMax(ohi);
    // a little under the obstacle's lowest point, so that the two do not overlap in depth
    ground = std::min(ground, olo.y() - 1e-3 * std::max((ohi - olo).maxCoeff(), 1e-3));
  }
  const Vec3 center = 0.5 * (lo + hi);
  const double extent = std::max((hi - lo).maxCoeff(), 1e-3);
  spec.ground_height = float(r.ground_height ? *r.ground_height : ground);
  spec.ground_extent = float(6 * extent);
  if (r.scalar == "contacts") {  // 0: free (white), 1: a vertex in a contact of the step (red)
    spec.strain_lo = 0;
    spec.strain_hi = 1;
  }
  if (r.scalar == "shear") {  // 0 to the first woven material's bound
    spec.strain_lo = 0;
    spec.strain_hi = 0.1f;
    for (const auto& m : model.materials)
      if (m.anisotropic) {
        spec.strain_hi = float(std::max(m.anisotropic->shear, 1e-3));
        break;
      }
  }
  if (r.scalar == "speed") {
    spec.strain_lo = float(r.speed_range ? (*r.speed_range)[0] : 0.0);
    spec.strain_hi = float(r.speed_range ? (*r.speed_range)[1] : 1.0);  // fit_scalar_range fits it per frame
  }
  // a degenerate range would put the colour bar's ticks at NaN
  if (spec.strain_hi - spec.strain_lo < 1e-4f) {
    spec.strain_lo -= 0.01f;
    spec.strain_hi += 0.01f;
  }
  const Vec3 target = r.camera.target ? *r.camera.target : center;
  Vec3 eye;
  if (r.camera.eye && (*r.camera.eye - target).norm() > 1e-9) {
    eye = *r.camera.eye;
  } else {
    const double radius = 0.5 * (hi - lo).norm();
    const double dist = 1.3 * radius / std::sin(r.camera.fov * M_PI / 360.0);
    eye = target + dist * Vec3(0.35, 0.3, 1.0).normalized();
  }
  spec.camera.eye = {float(eye.x()), float(eye.y()), float(eye.z())};
  spec.camera.target = {float(target.x()), float(target.y()), float(target.z())};
  spec.camera.up = {float(r.camera.up.x()), float(r.camera.up.y()), float(r.camera.up.z())};
  spec.camera.fov = float(r.camera.fov);
  return spec;
}

// Below this many rows the overlay is compact: the figures a reader needs to trust the frame
// (step and time, the strain range, violation and flipped count, the solver's answer, contacts),
// not the per-stage timings, so that it covers at most about 15% of a 480 x 360 frame with the
// colour bar (tests/app/frame_test.cpp measures it).
constexpr int kCompactHeight = 600;

Overlay make_overlay(const Scene& scene, const OverlayStats& s) {
  Overlay o;
  o.title = scene.name;
  char buf[96];
  auto row = [&](const char* k, const char* fmt, auto... v) {
    std::snprintf(buf, sizeof buf, fmt, v...);
    o.rows.emplace_back(k, buf);
  };
  const bool compact = scene.render.height < kCompactHeight;
  // auto names what it chose this step: "auto (global)"
  const std::string mode = s.limiting.mode == "auto" && !s.limiting.mode_used.empty()
                               ? "auto (" + s.limiting.mode_used + ")"
                               : s.limiting.mode;
  const char* status = s.limiting_status.empty() ? to_string(s.limiting.status) : s.limiting_status.c_str();
  if (compact) {
    row("step", "%d / %d, %.3f s", s.step, scene.sim.steps, s.t);
    row("strain", "%.4f .. %.4f", s.strain.min_sigma, s.strain.max_sigma);
    if (s.strain.max_violation)
      row("violation", "%.1e, %d flipped", *s.strain.max_violation, s.strain.flipped);
    else
      row("flipped", "%d", s.strain.flipped);
    if (s.step > 0 && s.limiting.active) row("solver", "%s %s", s.limiting.solver.c_str(), status);
    if (s.step > 0 && s.collisions.active)
      row("contacts", "%d, %d left%s", s.collisions.detected, s.collisions.remaining,
          s.collisions.failsafe ? ", fail-safe" : "");
    return o;
  }
  row("frame", "%d", s.frame);
  row("step", "%d / %d", s.step, scene.sim.steps);
  row("time", "%.3f s", s.t);
  row("max strain", "%.4f", s.strain.max_sigma);
  row("min strain", "%.4f", s.strain.min_sigma);
  if (s.strain.max_violation) row("violation", "%.2e", *s.strain.max_violation);
  row("flipped", "%d", s.strain.flipped);
  if (s.step > 0) row("newton", "%d iterations", s.newton_iterations);
  if (s.step > 0 && s.limiting.active)
    row("strain solver", "%s %s, %d it, %s", s.limiting.solver.c_str(), mode.c_str(), s.limiting.iterations, status);
  if (s.step > 0 && s.collisions.active)
    row("contacts", "%d found, %d left, %d it.%s", s.collisions.detected, s.collisions.remaining,
        s.collisions.iterations, s.collisions.failsafe ? ", fail-safe" : "");
  if (scene.render.solver_plot && s.step > 0 && s.limiting.active && s.limiting.iterations > 0 &&
      !s.limiting.trace.empty()) {
    for (const auto& t : s.limiting.trace) o.plot.push_back(float(std::log10(std::max(t.max_violation, 1e-16))));
    char lab[96];
    std::snprintf(lab, sizeof lab, "log10 violation, %d iterations, %.1f ms", s.limiting.iterations,
                  1e3 * s.limiting.trace.back().wall_s);
    o.plot_label = lab;
  }
  for (const auto& w : s.wall) row(w.name.c_str(), "%.2f ms", 1e3 * w.seconds);
  return o;
}

}  // namespace taut
