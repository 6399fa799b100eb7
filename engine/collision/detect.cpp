#include "engine/collision/detect.hpp"

#include <algorithm>
#include <optional>

#include "engine/collision/ccd.hpp"

namespace taut {
namespace {

Points posed(const Points& body, const Pose& p) {
  Points out(body.rows(), 3);
  for (int i = 0; i < body.rows(); ++i) out.row(i) = p.apply(body.row(i).transpose()).transpose();
  return out;
}

ContactPoint sim_point(int v) {
  ContactPoint p;
  p.vertex = v;
  return p;
}
ContactPoint obstacle_point(const Points& o0, const Points& o1, int i) {
  ContactPoint p;
  p.start = o0.row(i).transpose();
  p.end = o1.row(i).transpose();
  return p;
}

// the narrow phase of a list of candidate pairs, in parallel, keeping the order of the candidates
template <class Make>
void narrow(int n, std::vector<Contact>& out, Make&& make) {
  std::vector<std::optional<Contact>> hits(n);
#pragma omp parallel for schedule(dynamic, 64)
  for (int i = 0; i < n; ++i) hits[i] = make(i);
  for (auto& h : hits)
    if (h) out.push_back(*h);
}

// A pair that starts closer than twice the threshold is a contact only if it comes within half
// its starting distance. Otherwise every iteration would find it again at t = 0 whatever the
// response does (a row can push the pair out to the gap by the end of the step, not at its start).
CcdResult pair_ccd(bool vf, const std::array<Vec3, 4>& s0, const std::array<Vec3, 4>& s1, const CcdOptions& co) {
  const CcdResult h = vf ? vertex_face_ccd(s0, s1, co) : edge_edge_ccd(s0, s1, co);
  if (!h.hit || !(co.thickness > 0)) return h;
  const double d0 =
      vf ? point_triangle_distance(s0[0], s0[1], s0[2], s0[3]) : segment_segment_distance(s0[0], s0[1], s0[2], s0[3]);
  if (!(d0 > 0) || d0 >= 2 * co.thickness) return h;
  CcdOptions near = co;
  near.thickness = d0 / 2;
  return vf ? vertex_face_ccd(s0, s1, near) : edge_edge_ccd(s0, s1, near);
}

}  // namespace

CollisionGeometry collision_geometry(const Model& model) {
  CollisionGeometry g;
  int n = 0;
  for (const auto& m : model.meshes) n += int(m.surface.rows());
  g.tris.resize(n, 3);
  n = 0;
  for (const auto& m : model.meshes) {
    g.tris.middleRows(n, m.surface.rows()) = m.surface;
    n += int(m.surface.rows());
  }
  g.edges = unique_edges(g.tris);
  g.topology = mesh_topology(model.num_vertices(), g.tris, g.edges);
  g.pinned = model.pinned;
  {
    std::vector<char> on(size_t(model.num_vertices()), 0);
    for (Eigen::Index f = 0; f < g.tris.rows(); ++f)
      for (int c = 0; c < 3; ++c) on[size_t(g.tris(f, c))] = 1;
    for (int v = 0; v < model.num_vertices(); ++v)
      if (on[size_t(v)]) g.surface_vertices.push_back(v);
  }
  for (const auto& o : model.obstacles) {
    CollisionGeometry::Obstacle go;
    go.convex = o.convex;
    go.halfspace = o.shape.kind == ShapeKind::Plane;
    if (go.halfspace) {
      // nothing to prepare: the test is a signed distance
    } else if (o.convex) {
      go.body = convex_body(o);
      // half the thickness, the detection threshold: the response's loop ends only when
      // detection finds no cloth that close, so a check mesh standing off the shape by less
      // flags only cloth that the response's own detection would have caught
      const double thickness = model.collisions ? model.collisions->thickness : 1e-3;
      CircumscribedMesh cm = circumscribed_mesh(o, thickness / 2);
      if (cm.available) {
        go.check = std::move(cm.mesh);
        go.check_edges = unique_edges(go.check.f);
        go.check_topology = mesh_topology(int(go.check.x.rows()), go.check.f, go.check_edges);
        go.sagitta = cm.sagitta;
        go.check_inner = INFINITY;
        for (int f = 0; f < go.check.f.rows(); ++f) {
          const Vec3 a = go.check.x.row(go.check.f(f, 0)), b = go.check.x.row(go.check.f(f, 1)),
                     c = go.check.x.row(go.check.f(f, 2));
          const Vec3 n = (b - a).cross(c - a);
          if (n.norm() > 0) go.check_inner = std::min(go.check_inner, n.normalized().dot(a));
        }
        go.has_check = go.check_inner > 0;  // the origin inside: scaling about it grows the mesh
      }
    } else {
      go.tris = o.body.f;
      go.edges = unique_edges(go.tris);
      go.topology = mesh_topology(int(o.body.x.rows()), go.tris, go.edges);
    }
    g.obstacles.push_back(std::move(go));
  }
  return g;
}

namespace {

// One call of detect_contacts: the step's motion, the options, and the contacts found so far, in
// the order the candidates come (self pairs, then each obstacle in turn).
class Detection {
 public:
  Detection(const Model& model, const CollisionGeometry& g, const Points& x0, const Points& x1,
            const std::vector<Pose>& p0, const std::vector<Pose>& p1, const DetectOptions& opt)
      : model_(model),
        g_(g),
        x0_(x0),
        x1_(x1),
        p0_(p0),
        p1_(p1),
        opt_(opt),
        cloth_{x0, x1, g.tris, g.edges, &g.topology} {
    co_.thickness = opt.threshold;
  }
  void self_pairs();
  void convex_obstacle(int k);
  void halfspace_obstacle(int k);
  void mesh_obstacle(int k, const Points& body, const Tris& tris, const Edges& edges, const MeshTopology& topology);
  std::vector<Contact> take() { return std::move(out_); }

 private:
  static std::array<Vec3, 4> corners(const Points& x, int a, int b, int c, int d) {
    return {x.row(a).transpose(), x.row(b).transpose(), x.row(c).transpose(), x.row(d).transpose()};
  }
  bool movable(std::initializer_list<int> vs) const {
    for (int v : vs)
      if (v >= 0 && !g_.pinned[v]) return true;
    return false;
  }
  Contact vf_contact(const CcdResult& h, std::array<ContactPoint, 4> p, int obstacle) const {
    Contact c;
    c.kind = Contact::Kind::VertexFace;
    c.p = p;
    c.w = {1, -h.alpha[1], -h.alpha[2], -h.alpha[3]};
    c.normal = h.normal;
    c.gap = opt_.gap;
    c.t = h.t;
    c.obstacle = obstacle;
    return c;
  }
  Contact ee_contact(const CcdResult& h, std::array<ContactPoint, 4> p, int obstacle) const {
    Contact c = vf_contact(h, p, obstacle);
    c.kind = Contact::Kind::EdgeEdge;
    c.w = {h.alpha[0], h.alpha[1], -h.alpha[2], -h.alpha[3]};
    return c;
  }

  const Model& model_;
  const CollisionGeometry& g_;
  const Points &x0_, &x1_;
  const std::vector<Pose>&p0_, &p1_;
  const DetectOptions& opt_;
  const SweptMesh cloth_;
  CcdOptions co_;
  std::vector<Aabb> faces_;  // the cloth's swept face boxes, for convex obstacles (made at the first)
  std::vector<Contact> out_;
};

void Detection::self_pairs() {
  const Candidates c = self_candidates(cloth_, opt_.threshold);
  const Tris& tris = g_.tris;
  narrow(int(c.vf.size()), out_, [&](int i) -> std::optional<Contact> {
    const int v = c.vf[i].vertex, a = tris(c.vf[i].face, 0), b = tris(c.vf[i].face, 1), d = tris(c.vf[i].face, 2);
    if (!movable({v, a, b, d})) return std::nullopt;
    const CcdResult h = pair_ccd(true, corners(x0_, v, a, b, d), corners(x1_, v, a, b, d), co_);
    if (!h.hit) return std::nullopt;
    return vf_contact(h, {sim_point(v), sim_point(a), sim_point(b), sim_point(d)}, -1);
  });
  narrow(int(c.ee.size()), out_, [&](int i) -> std::optional<Contact> {
    const auto [a, b] = g_.edges[c.ee[i].a];
    const auto [e, f] = g_.edges[c.ee[i].b];
    if (!movable({a, b, e, f})) return std::nullopt;
    const CcdResult h = pair_ccd(false, corners(x0_, a, b, e, f), corners(x1_, a, b, e, f), co_);
    if (!h.hit) return std::nullopt;
    return ee_contact(h, {sim_point(a), sim_point(b), sim_point(e), sim_point(f)}, -1);
  });
}

// A triangle whose end position is within this share of the gap of a convex shape is a resting
// contact. Well below 1, so that GJK separates a triangle the projection put at the gap (its rows
// hold it there along their plane's normal, so at least the gap from the shape) with room to spare.
constexpr double kRestingShare = 0.75;

// A convex shape (libccd) against every cloth face near its swept bounding sphere: a face that
// touches it gives its corners one plane row each.
void Detection::convex_obstacle(int k) {
  const auto& go = g_.obstacles[k];
  const ObstacleInfo& info = model_.obstacles[k];
  const Tris& tris = g_.tris;
  if (faces_.empty()) faces_ = face_boxes(cloth_, opt_.threshold);
  Aabb box;
  const double r = info.bound_radius + opt_.threshold;
  box.lo = p0_[k].t.cwiseMin(p1_[k].t).array() - r;
  box.hi = p0_[k].t.cwiseMax(p1_[k].t).array() + r;
  std::vector<int> near;
  for (int f = 0; f < int(faces_.size()); ++f)
    if (overlap(faces_[f], box) && movable({tris(f, 0), tris(f, 1), tris(f, 2)})) near.push_back(f);
  std::vector<std::optional<ConvexPlane>> planes(near.size());
#pragma omp parallel for schedule(dynamic, 16)
  for (int i = 0; i < int(near.size()); ++i) {
    const int f = near[i];
    Corners a0, a1;
    for (int j = 0; j < 3; ++j) {
      a0[j] = x0_.row(tris(f, j)).transpose();
      a1[j] = x1_.row(tris(f, j)).transpose();
    }
    // a triangle that ends resting within kRestingShare of the gap is a contact too, so that one
    // lying on the shape is pushed back to the gap before it sinks below the threshold (the final
    // check's circumscribed mesh stands up to half the thickness off the shape)
    const bool resting =
        opt_.threshold > 0 && convex_swept_hit(go.body, p1_[k], p1_[k], a1, a1, kRestingShare * opt_.gap);
    if (!resting && !convex_swept_hit(go.body, p0_[k], p1_[k], a0, a1, opt_.threshold)) continue;
    const ConvexPlane plane = convex_plane(go.body, p0_[k], p1_[k], a0, opt_.gap);
    // as pair_ccd: a triangle that starts close counts if it comes within half its start gap
    const double g0 = plane.start_gap;
    if (!resting && opt_.threshold > 0 && g0 > 0 && g0 < 2 * opt_.threshold &&
        !convex_swept_hit(go.body, p0_[k], p1_[k], a0, a1, g0 / 2))
      continue;
    planes[i] = plane;
  }
  for (size_t i = 0; i < near.size(); ++i) {
    if (!planes[i]) continue;
    for (int j = 0; j < 3; ++j) {
      const int v = tris(near[i], j);
      if (g_.pinned[v]) continue;
      Contact c;
      c.kind = Contact::Kind::Plane;
      c.p[0] = sim_point(v);
      c.w = {1, 0, 0, 0};
      c.normal = planes[i]->normal;
      c.gap = planes[i]->offset;
      c.obstacle = k;
      out_.push_back(c);
    }
  }
}

// A half-space (body y <= 0): for the response, a cloth vertex is a contact when it ends the step
// within the gap; for the final check (zero threshold), when its path goes below the plane. With
// the body translating, the height is linear along the step, so its least value is at an end: the
// test is exact, and it is also the final check's ground truth. A turning plane bends the vertex's
// path in the body frame by at most rotation_slack, which the test subtracts (conservative). Any
// cloth triangle or edge that crosses the plane has a vertex that does, so vertices are all a
// half-space needs; each gives one plane row.
//
// The row holds a vertex at the gap to the projection's accuracy; a vertex this share of the gap
// inside it counts again (1e-3 of a 2 mm gap: 2 micrometres).
constexpr double kResting = 1e-3;

void Detection::halfspace_obstacle(int k) {
  const Pose &q0 = p0_[k], &q1 = p1_[k];
  const Vec3 n0 = q0.R.col(1), n1 = q1.R.col(1);
  const bool turns = !q0.R.isApprox(q1.R, 0.0);
  const std::vector<int>& verts = g_.surface_vertices;
  const double threshold = opt_.threshold;
  narrow(int(verts.size()), out_, [&](int i) -> std::optional<Contact> {
    const int v = verts[size_t(i)];
    if (g_.pinned[size_t(v)]) return std::nullopt;
    const Vec3 a = x0_.row(v).transpose(), b = x1_.row(v).transpose();
    const double h0 = n0.dot(a - q0.t), h1 = n1.dot(b - q1.t);
    const double slack = turns ? rotation_slack(q0.R, q1.R, std::max((a - q0.t).norm(), (b - q1.t).norm())) : 0.0;
    // The final check (zero threshold): any point of the path below the plane. The response: a
    // vertex that ends within the gap, so that one resting on the plane is a contact at every
    // step and its normal push (what friction acts on) is steady, not a burst every few steps.
    // A vertex the projection put at the gap is not found again (kResting of the gap to spare).
    const bool hit = threshold > 0 ? h1 - slack < opt_.gap * (1 - kResting) : std::min(h0, h1) - slack < 0;
    if (!hit) return std::nullopt;
    Contact c;
    c.kind = Contact::Kind::Plane;
    c.p[0] = sim_point(v);
    c.w = {1, 0, 0, 0};
    c.normal = n1;
    c.gap = n1.dot(q1.t) + opt_.gap;
    c.obstacle = k;
    return c;
  });
}

// A triangle-mesh obstacle: its vertices against cloth faces, cloth vertices against its faces,
// and edges against edges, through the same CCD as the cloth.
void Detection::mesh_obstacle(int k, const Points& body, const Tris& otris, const Edges& oedges,
                              const MeshTopology& topology) {
  const Tris& tris = g_.tris;
  const Points o0 = posed(body, p0_[k]), o1 = posed(body, p1_[k]);
  const SweptMesh ob{o0, o1, otris, oedges, &topology};
  const Candidates c = obstacle_candidates(cloth_, ob, opt_.threshold);
  narrow(int(c.vf.size()), out_, [&](int i) -> std::optional<Contact> {
    const int v = c.vf[i].vertex;
    if (g_.pinned[v]) return std::nullopt;
    const int a = otris(c.vf[i].face, 0), b = otris(c.vf[i].face, 1), d = otris(c.vf[i].face, 2);
    std::array<Vec3, 4> s0{Vec3(x0_.row(v)), Vec3(o0.row(a)), Vec3(o0.row(b)), Vec3(o0.row(d))};
    std::array<Vec3, 4> s1{Vec3(x1_.row(v)), Vec3(o1.row(a)), Vec3(o1.row(b)), Vec3(o1.row(d))};
    const CcdResult h = pair_ccd(true, s0, s1, co_);
    if (!h.hit) return std::nullopt;
    return vf_contact(
        h, {sim_point(v), obstacle_point(o0, o1, a), obstacle_point(o0, o1, b), obstacle_point(o0, o1, d)}, k);
  });
  narrow(int(c.fv.size()), out_, [&](int i) -> std::optional<Contact> {
    const int v = c.fv[i].vertex;  // obstacle vertex against a cloth face
    const int a = tris(c.fv[i].face, 0), b = tris(c.fv[i].face, 1), d = tris(c.fv[i].face, 2);
    if (!movable({a, b, d})) return std::nullopt;
    std::array<Vec3, 4> s0{Vec3(o0.row(v)), Vec3(x0_.row(a)), Vec3(x0_.row(b)), Vec3(x0_.row(d))};
    std::array<Vec3, 4> s1{Vec3(o1.row(v)), Vec3(x1_.row(a)), Vec3(x1_.row(b)), Vec3(x1_.row(d))};
    const CcdResult h = pair_ccd(true, s0, s1, co_);
    if (!h.hit) return std::nullopt;
    return vf_contact(h, {obstacle_point(o0, o1, v), sim_point(a), sim_point(b), sim_point(d)}, k);
  });
  narrow(int(c.ee.size()), out_, [&](int i) -> std::optional<Contact> {
    const auto [a, b] = g_.edges[c.ee[i].a];
    const auto [e, f] = oedges[c.ee[i].b];
    if (!movable({a, b})) return std::nullopt;
    std::array<Vec3, 4> s0{Vec3(x0_.row(a)), Vec3(x0_.row(b)), Vec3(o0.row(e)), Vec3(o0.row(f))};
    std::array<Vec3, 4> s1{Vec3(x1_.row(a)), Vec3(x1_.row(b)), Vec3(o1.row(e)), Vec3(o1.row(f))};
    const CcdResult h = pair_ccd(false, s0, s1, co_);
    if (!h.hit) return std::nullopt;
    return ee_contact(h, {sim_point(a), sim_point(b), obstacle_point(o0, o1, e), obstacle_point(o0, o1, f)}, k);
  });
}

}  // namespace

std::vector<Contact> detect_contacts(const Model& model, const CollisionGeometry& g, const Points& x0, const Points& x1,
                                     const std::vector<Pose>& p0, const std::vector<Pose>& p1,
                                     const DetectOptions& opt) {
  Detection d(model, g, x0, x1, p0, p1, opt);
  if (opt.self) d.self_pairs();
  for (int k = 0; k < int(g.obstacles.size()); ++k) {
    const CollisionGeometry::Obstacle& go = g.obstacles[k];
    if (go.halfspace) {
      d.halfspace_obstacle(k);  // exact, so its own ground truth
    } else if (go.convex && opt.ground_truth && go.has_check) {
      // Its vertices go straight from pose to pose, as a mesh obstacle's do; a body turning in the
      // step would cut inside its true path by up to the turn's sagitta at the bound radius
      // (rotation_slack), so the mesh grows by that much about the origin (every face's plane
      // moves out by at least it) for the step.
      const double slack = rotation_slack(p0[k].R, p1[k].R, model.obstacles[k].bound_radius);
      d.mesh_obstacle(k, go.check.x * (1 + slack / go.check_inner), go.check.f, go.check_edges, go.check_topology);
    } else if (go.convex)
      d.convex_obstacle(k);
    else
      d.mesh_obstacle(k, model.obstacles[k].body.x, go.tris, go.edges, go.topology);
  }
  return d.take();
}

// A resting pair's direction is at most 10 degrees from its face's normal: the vertex lies over
// the face. Side-on pairs (a layer's edge beside a vertex of the other, neighbours in one sheet)
// are left to detection; as rows held from the start they would stop a sliding layer.
constexpr double kRestingCos = 0.985;

std::vector<Contact> resting_contacts(const CollisionGeometry& g, const Points& x0, double within, double gap) {
  const SweptMesh still{x0, x0, g.tris, g.edges, &g.topology};
  const Candidates c = self_candidates(still, within);
  // per vertex, its nearest face (candidates come sorted, so ties go to the first)
  std::vector<std::pair<double, Contact>> best(size_t(x0.rows()), {within, Contact{}});
  std::vector<char> found(size_t(x0.rows()), 0);
  for (const VfPair& p : c.vf) {
    const int v = p.vertex, a = g.tris(p.face, 0), b = g.tris(p.face, 1), d = g.tris(p.face, 2);
    if (g.pinned[v] && g.pinned[a] && g.pinned[b] && g.pinned[d]) continue;
    const Vec3 X = x0.row(v).transpose(), A = x0.row(a).transpose(), B = x0.row(b).transpose(),
               D = x0.row(d).transpose();
    const Closest q = point_triangle_closest(X, A, B, D);
    if (!(q.distance > 0) || q.distance >= best[size_t(v)].first) continue;
    const Vec3 n = (X - (q.w[0] * A + q.w[1] * B + q.w[2] * D)) / q.distance;
    const Vec3 face = (B - A).cross(D - A);
    if (!(face.norm() > 0) || std::abs(n.dot(face.normalized())) < kRestingCos) continue;
    Contact k;
    k.kind = Contact::Kind::VertexFace;
    k.p = {sim_point(v), sim_point(a), sim_point(b), sim_point(d)};
    k.w = {1, -q.w[0], -q.w[1], -q.w[2]};
    k.normal = n;
    k.gap = gap;
    best[size_t(v)] = {q.distance, k};
    found[size_t(v)] = 1;
  }
  std::vector<Contact> out;
  for (size_t v = 0; v < found.size(); ++v)
    if (found[v]) out.push_back(best[v].second);
  return out;
}

}  // namespace taut
