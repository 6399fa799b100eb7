#include "engine/collision/response.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <iterator>
#include <map>
#include <numeric>
#include <optional>

#include "engine/collision/ccd.hpp"
#include "engine/projection/strain.hpp"
#include "engine/solvers/local.hpp"

namespace taut {
namespace {

using clock_type = std::chrono::steady_clock;
double since(clock_type::time_point t0) { return std::chrono::duration<double>(clock_type::now() - t0).count(); }

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(int a, int b) { parent[find(a)] = find(b); }
};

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

// where a contact point is at the start of the step
Vec3 start_position(const ContactPoint& p, const Points& x0) {
  return p.vertex >= 0 ? Vec3(x0.row(p.vertex).transpose()) : p.start;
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
  g.pinned = model.pinned;
  for (const auto& o : model.obstacles) {
    CollisionGeometry::Obstacle go;
    go.convex = o.convex;
    if (o.convex) {
      go.body = convex_body(o);
    } else {
      go.tris = o.body.f;
      go.edges = unique_edges(go.tris);
    }
    g.obstacles.push_back(std::move(go));
  }
  return g;
}

std::vector<Contact> detect_contacts(const Model& model, const CollisionGeometry& g, const Points& x0, const Points& x1,
                                     const std::vector<Pose>& p0, const std::vector<Pose>& p1,
                                     const DetectOptions& opt) {
  std::vector<Contact> out;
  const SweptMesh cloth{x0, x1, g.tris, g.edges};
  CcdOptions co;
  co.thickness = opt.threshold;
  auto arr = [](const Points& x, int a, int b, int c, int d) {
    return std::array<Vec3, 4>{x.row(a).transpose(), x.row(b).transpose(), x.row(c).transpose(), x.row(d).transpose()};
  };
  auto movable = [&](std::initializer_list<int> vs) {
    for (int v : vs)
      if (v >= 0 && !g.pinned[v]) return true;
    return false;
  };
  auto vf_contact = [&](const CcdResult& h, std::array<ContactPoint, 4> p, int obstacle) {
    Contact c;
    c.kind = Contact::Kind::VertexFace;
    c.p = p;
    c.w = {1, -h.alpha[1], -h.alpha[2], -h.alpha[3]};
    c.normal = h.normal;
    c.gap = opt.gap;
    c.t = h.t;
    c.obstacle = obstacle;
    return c;
  };
  auto ee_contact = [&](const CcdResult& h, std::array<ContactPoint, 4> p, int obstacle) {
    Contact c = vf_contact(h, p, obstacle);
    c.kind = Contact::Kind::EdgeEdge;
    c.w = {h.alpha[0], h.alpha[1], -h.alpha[2], -h.alpha[3]};
    return c;
  };

  if (opt.self) {
    const Candidates c = self_candidates(cloth, opt.threshold);
    narrow(int(c.vf.size()), out, [&](int i) -> std::optional<Contact> {
      const int v = c.vf[i].vertex, a = g.tris(c.vf[i].face, 0), b = g.tris(c.vf[i].face, 1),
                d = g.tris(c.vf[i].face, 2);
      if (!movable({v, a, b, d})) return std::nullopt;
      const CcdResult h = pair_ccd(true, arr(x0, v, a, b, d), arr(x1, v, a, b, d), co);
      if (!h.hit) return std::nullopt;
      return vf_contact(h, {sim_point(v), sim_point(a), sim_point(b), sim_point(d)}, -1);
    });
    narrow(int(c.ee.size()), out, [&](int i) -> std::optional<Contact> {
      const auto [a, b] = g.edges[c.ee[i].a];
      const auto [e, f] = g.edges[c.ee[i].b];
      if (!movable({a, b, e, f})) return std::nullopt;
      const CcdResult h = pair_ccd(false, arr(x0, a, b, e, f), arr(x1, a, b, e, f), co);
      if (!h.hit) return std::nullopt;
      return ee_contact(h, {sim_point(a), sim_point(b), sim_point(e), sim_point(f)}, -1);
    });
  }

  std::vector<Aabb> faces;  // the cloth's swept face boxes, for convex obstacles
  for (size_t k = 0; k < g.obstacles.size(); ++k) {
    const auto& go = g.obstacles[k];
    const ObstacleInfo& info = model.obstacles[k];
    if (go.convex) {
      if (faces.empty()) faces = face_boxes(cloth, opt.threshold);
      Aabb box;
      const double r = info.bound_radius + opt.threshold;
      box.lo = p0[k].t.cwiseMin(p1[k].t).array() - r;
      box.hi = p0[k].t.cwiseMax(p1[k].t).array() + r;
      std::vector<int> near;
      for (int f = 0; f < int(faces.size()); ++f)
        if (overlap(faces[f], box) && movable({g.tris(f, 0), g.tris(f, 1), g.tris(f, 2)})) near.push_back(f);
      std::vector<std::optional<ConvexPlane>> planes(near.size());
#pragma omp parallel for schedule(dynamic, 16)
      for (int i = 0; i < int(near.size()); ++i) {
        const int f = near[i];
        Corners a0, a1;
        for (int j = 0; j < 3; ++j) {
          a0[j] = x0.row(g.tris(f, j)).transpose();
          a1[j] = x1.row(g.tris(f, j)).transpose();
        }
        if (!convex_swept_hit(go.body, p0[k], p1[k], a0, a1, opt.threshold)) continue;
        const ConvexPlane plane = convex_plane(go.body, p0[k], p1[k], a0, opt.gap);
        // as pair_ccd: a triangle that starts close counts if it comes within half its start gap
        const double g0 = plane.start_gap;
        if (opt.threshold > 0 && g0 > 0 && g0 < 2 * opt.threshold &&
            !convex_swept_hit(go.body, p0[k], p1[k], a0, a1, g0 / 2))
          continue;
        planes[i] = plane;
      }
      for (size_t i = 0; i < near.size(); ++i) {
        if (!planes[i]) continue;
        for (int j = 0; j < 3; ++j) {
          const int v = g.tris(near[i], j);
          if (g.pinned[v]) continue;
          Contact c;
          c.kind = Contact::Kind::Plane;
          c.p[0] = sim_point(v);
          c.w = {1, 0, 0, 0};
          c.normal = planes[i]->normal;
          c.gap = planes[i]->offset;
          c.obstacle = int(k);
          out.push_back(c);
        }
      }
      continue;
    }
    const Points o0 = posed(info.body.x, p0[k]), o1 = posed(info.body.x, p1[k]);
    const SweptMesh ob{o0, o1, go.tris, go.edges};
    const Candidates c = obstacle_candidates(cloth, ob, opt.threshold);
    const int K = int(k);
    narrow(int(c.vf.size()), out, [&](int i) -> std::optional<Contact> {
      const int v = c.vf[i].vertex;
      if (g.pinned[v]) return std::nullopt;
      const int a = go.tris(c.vf[i].face, 0), b = go.tris(c.vf[i].face, 1), d = go.tris(c.vf[i].face, 2);
      std::array<Vec3, 4> s0{Vec3(x0.row(v)), Vec3(o0.row(a)), Vec3(o0.row(b)), Vec3(o0.row(d))};
      std::array<Vec3, 4> s1{Vec3(x1.row(v)), Vec3(o1.row(a)), Vec3(o1.row(b)), Vec3(o1.row(d))};
      const CcdResult h = pair_ccd(true, s0, s1, co);
      if (!h.hit) return std::nullopt;
      return vf_contact(
          h, {sim_point(v), obstacle_point(o0, o1, a), obstacle_point(o0, o1, b), obstacle_point(o0, o1, d)}, K);
    });
    narrow(int(c.fv.size()), out, [&](int i) -> std::optional<Contact> {
      const int v = c.fv[i].vertex;  // obstacle vertex against a cloth face
      const int a = g.tris(c.fv[i].face, 0), b = g.tris(c.fv[i].face, 1), d = g.tris(c.fv[i].face, 2);
      if (!movable({a, b, d})) return std::nullopt;
      std::array<Vec3, 4> s0{Vec3(o0.row(v)), Vec3(x0.row(a)), Vec3(x0.row(b)), Vec3(x0.row(d))};
      std::array<Vec3, 4> s1{Vec3(o1.row(v)), Vec3(x1.row(a)), Vec3(x1.row(b)), Vec3(x1.row(d))};
      const CcdResult h = pair_ccd(true, s0, s1, co);
      if (!h.hit) return std::nullopt;
      return vf_contact(h, {obstacle_point(o0, o1, v), sim_point(a), sim_point(b), sim_point(d)}, K);
    });
    narrow(int(c.ee.size()), out, [&](int i) -> std::optional<Contact> {
      const auto [a, b] = g.edges[c.ee[i].a];
      const auto [e, f] = go.edges[c.ee[i].b];
      if (!movable({a, b})) return std::nullopt;
      std::array<Vec3, 4> s0{Vec3(x0.row(a)), Vec3(x0.row(b)), Vec3(o0.row(e)), Vec3(o0.row(f))};
      std::array<Vec3, 4> s1{Vec3(x1.row(a)), Vec3(x1.row(b)), Vec3(o1.row(e)), Vec3(o1.row(f))};
      const CcdResult h = pair_ccd(false, s0, s1, co);
      if (!h.hit) return std::nullopt;
      return ee_contact(h, {sim_point(a), sim_point(b), obstacle_point(o0, o1, e), obstacle_point(o0, o1, f)}, K);
    });
  }
  return out;
}

LinearRow contact_row(const Contact& c) {
  LinearRow row;
  double constant = 0;
  for (int k = 0; k < 4; ++k) {
    if (c.w[k] == 0) continue;
    if (c.p[k].vertex >= 0)
      row.terms.push_back({c.p[k].vertex, c.w[k] * c.normal});
    else
      constant += c.w[k] * c.normal.dot(c.p[k].end);
  }
  row.lo = c.gap - constant;
  row.label = c.kind == Contact::Kind::VertexFace ? "vf" : c.kind == Contact::Kind::EdgeEdge ? "ee" : "plane";
  return row;
}

CollisionHandler::CollisionHandler(const Model& model) : def_(*model.collisions), geom_(collision_geometry(model)) {
  settings_.tolerance = 1e-8;
  settings_.max_iterations = 100;
  // One frame round per detection iteration: its solution meets every constraint, and further
  // rounds (which only lower the objective) would double the cost of every iteration.
  settings_.max_rounds = 1;
  solver_ = make_solver("ipm", settings_);
  local_.rings = 2;
  local_.ring_factor = 2;
  // rings 2, 4, 8, 16: a zone still violating its strain limits after that is kept as it is (the
  // contacts are met) and the next step's strain stage goes on from there
  local_.max_passes = 4;
}

namespace {

constexpr double kInteriorWeight = 0.1;

bool accepted(SolveStatus s) { return s == SolveStatus::Optimal || s == SolveStatus::IterationLimit; }

// The contacts gathered in a step, by pair: a pair found again unchanged (the same weights,
// normal and gap) adds nothing but a copy of its row, which only makes the projection worse
// conditioned.
using ContactIndex = std::map<std::array<int, 6>, std::vector<int>>;
void add_new(std::vector<Contact>& all, const std::vector<Contact>& found, ContactIndex& seen) {
  auto same = [](const Contact& a, const Contact& b) {
    for (int k = 0; k < 4; ++k)
      if (std::abs(a.w[k] - b.w[k]) > 1e-12 || (a.p[k].vertex < 0 && a.p[k].end != b.p[k].end)) return false;
    return (a.normal - b.normal).cwiseAbs().maxCoeff() <= 1e-12 && std::abs(a.gap - b.gap) <= 1e-15;
  };
  for (const Contact& c : found) {
    std::vector<int>& list =
        seen[{int(c.kind), c.obstacle, c.p[0].vertex, c.p[1].vertex, c.p[2].vertex, c.p[3].vertex}];
    if (std::any_of(list.begin(), list.end(), [&](int i) { return same(all[i], c); })) continue;
    list.push_back(int(all.size()));
    all.push_back(c);
  }
}

// Whether the contact rows (from `first` on) hold at x. A projection that ran out of passes may
// leave strain limits unmet (the next step's strain stage goes on from there) but not these: a
// row short by more than half the gap is found again, the same, by the next detection. One
// percent of the gap is far inside that and far outside the solver's tolerance.
bool rows_met(const ProjectionProblem& p, size_t first, const Points& x, double gap) {
  for (size_t r = first; r < p.rows.size(); ++r)
    if (row_value(p.rows[r], x) < p.rows[r].lo - 1e-2 * gap) return false;
  return true;
}

// the fixed points of a contact's obstacle side join the problem at their end positions
int add_fixed_point(ProjectionProblem& p, const Vec3& x) {
  const int i = p.num_points();
  p.mass.conservativeResize(i + 1);
  p.mass[i] = 1;
  p.target.conservativeResize(i + 1, 3);
  p.target.row(i) = x.transpose();
  p.fixed.push_back(1);
  if (p.fallback.rows() == i) {
    p.fallback.conservativeResize(i + 1, 3);
    p.fallback.row(i) = x.transpose();
  }
  return i;
}

// The paper's determinant constraint: det[q1 - q0, q2 - q0, q3 - q0] > 0, the sign it has at the
// start of the step, through Kovalsky's convex subset with the start's frame (a 3x3 lower LMI).
// `order` gives, per element point, which of the contact's points it is (two may be swapped to
// make the start's determinant positive); the caller sets the element's point indices.
std::optional<ProjElement> determinant_element(const Contact& c, const Points& x0, std::array<int, 4>& order) {
  order = {0, 1, 2, 3};
  // Only a pair that meets inside the face (inside both edges) keeps its side of the plane: a
  // vertex may pass the face's plane beside the face, and edges their lines beside the edges.
  const int from = c.kind == Contact::Kind::VertexFace ? 1 : 0;
  for (int k = from; k < 4; ++k)
    if (std::abs(c.w[k]) < kInteriorWeight) return std::nullopt;
  std::array<Vec3, 4> s;
  for (int k = 0; k < 4; ++k) s[k] = start_position(c.p[k], x0);
  Mat3 D;
  for (int k = 0; k < 3; ++k) D.col(k) = s[k + 1] - s[0];
  const double L = D.colwise().norm().mean();
  if (!(L > 0)) return std::nullopt;
  const double det = D.determinant();
  if (std::abs(det) < 1e-6 * L * L * L) return std::nullopt;  // nearly flat at the start: no side to keep
  // The frame: from the start, with the pair moved apart along its normal until the row holds
  // with room to spare. For a flat pair the subset (R^T F + F^T R) / 2 >= 0 is thin, and with the
  // start's own frame it may not reach as far as the row asks; with this frame the moved-apart
  // configuration meets both, so the pair alone is always feasible.
  double h0 = 0;
  for (int k = 0; k < 4; ++k) h0 += c.w[k] * c.normal.dot(s[k]);
  const double push = std::max(0.0, 1.5 * c.gap - h0);
  const int moved = c.kind == Contact::Kind::VertexFace ? 1 : 2;  // the vertex, or the first edge
  std::array<Vec3, 4> f = s;
  for (int k = 0; k < moved; ++k) f[k] += push * c.normal;
  Mat3 Df;
  for (int k = 0; k < 3; ++k) Df.col(k) = f[k + 1] - f[0];
  if (Df.determinant() * det <= 0) return std::nullopt;  // moving apart crossed the plane: no frame fits both
  if (det < 0) {
    std::swap(order[1], order[2]);
    Df.col(0).swap(Df.col(1));
  }
  ProjElement e = tet_element({0, 0, 0, 0}, Mat3::Identity() / L, 0.0, std::numeric_limits<double>::infinity());
  e.upper = false;
  e.frame = polar_rotation(Df / L);
  e.fixed_frame = true;
  return e;
}

// The sdp projection's levels, tried in order within a step (see project_sdp).
enum class StrainSet { None, NoFlip, Full };
struct SdpLevel {
  StrainSet strain;
  bool det;
  const char* note;
};
constexpr SdpLevel kLevels[] = {{StrainSet::Full, true, ""},
                                {StrainSet::Full, false, "determinant constraints dropped"},
                                {StrainSet::NoFlip, true, "strain limits relaxed to no inversion"},
                                {StrainSet::None, true, "strain constraints left to the strain stage"},
                                {StrainSet::None, false, "strain and determinant constraints dropped"}};
constexpr int kNumLevels = int(std::size(kLevels));
// where a response without strain constraints starts
constexpr int kFirstLevelWithoutStrain = 3;
static_assert(kLevels[kFirstLevelWithoutStrain].strain == StrainSet::None &&
              kLevels[kFirstLevelWithoutStrain - 1].strain != StrainSet::None);
// the no-inversion level's lower limit, as a fraction of the element's own
constexpr double kNoFlipFraction = 0.1;

}  // namespace

bool CollisionHandler::project_sdp(const Model& model, const Points& x0, const Points& target,
                                   const std::vector<Contact>& contacts, Points& x, CollisionReport& r) {
  const int n = model.num_vertices();
  ProjectionProblem p;
  p.mass = model.mass;
  p.target = target;
  p.fixed.assign(model.pinned.begin(), model.pinned.end());
  p.fallback = x0;
  // the strain constraints (and glue) of every strain-limited mesh, in global point indices
  for (size_t m = 0; m < model.meshes.size(); ++m) {
    const MeshInfo& mi = model.meshes[m];
    const MaterialDef& mat = model.materials[mi.material];
    if (!mat.strain_limits || !mat.limiting.enabled) continue;
    const ProjectionProblem s = strain_problem(model, int(m), x0, target, mat.limiting.aux_mass);
    const int first_aux = p.num_points();
    auto global = [&](int i) { return i < mi.num_vertices ? mi.first_vertex + i : first_aux + i - mi.num_vertices; };
    const int extra = s.num_points() - mi.num_vertices;
    p.mass.conservativeResize(first_aux + extra);
    p.target.conservativeResize(first_aux + extra, 3);
    p.fallback.conservativeResize(first_aux + extra, 3);
    for (int i = 0; i < extra; ++i) {
      p.mass[first_aux + i] = s.mass[mi.num_vertices + i];
      p.target.row(first_aux + i) = s.target.row(mi.num_vertices + i);
      p.fallback.row(first_aux + i) = s.fallback.row(mi.num_vertices + i);
      p.fixed.push_back(0);
    }
    for (ProjElement e : s.elements) {
      for (int& a : e.v) a = global(a);
      p.elements.push_back(e);
    }
    for (LinearRow row : s.rows) {
      for (auto& t : row.terms) t.point = global(t.point);
      p.rows.push_back(row);
    }
  }
  const size_t first_det = p.elements.size(), first_contact = p.rows.size();
  for (const Contact& c : contacts) {
    p.rows.push_back(contact_row(c));
    if (c.kind == Contact::Kind::Plane) continue;
    std::array<int, 4> order;
    std::optional<ProjElement> e = determinant_element(c, x0, order);
    if (!e) continue;
    for (int k = 0; k < 4; ++k) {
      const ContactPoint& q = c.p[order[k]];
      e->v[k] = q.vertex >= 0 ? q.vertex : add_fixed_point(p, q.end);
    }
    e->source = int(&c - contacts.data());
    p.elements.push_back(*e);
  }
  // The determinant LMIs are Kovalsky-style convex subsets with the start's frames: for a flat
  // pair (a vertex close to its face) they bound how far the vertex may move in any direction,
  // and with the rows and the strain LMIs they can leave nothing (pairs that turn or slide far
  // in one step, a layer pressed between a ball and another layer). The rows alone separate every
  // detected pair, so the projection falls back: without the determinants; then with the strain
  // limits relaxed to "no element turns over" (each element's lower LMI alone, at a tenth of its
  // lower limit), with the determinants; then without strain constraints; then with the rows
  // alone. Strain goes last: the next step's strain stage must restore the limits from a start
  // that breaks them, and its frames from such a start may admit nothing. A level that failed
  // (infeasible, a numerical failure, or contact rows still unmet when its passes ran out) is not
  // tried again in the step.
  Points xs;
  SolveReport sr;
  const std::vector<ProjElement> all_elements = p.elements;
  const bool has_strain = first_det > 0, has_det = all_elements.size() > first_det;
  std::optional<std::pair<StrainSet, bool>> tried;  // the element set of the last attempt
  bool ok = false;
  for (; level_ < kNumLevels; ++level_) {
    const SdpLevel& lv = kLevels[level_];
    const StrainSet strain = has_strain ? lv.strain : StrainSet::None;
    const bool det = lv.det && has_det;
    if (tried == std::make_pair(strain, det)) continue;  // the same problem as the level before
    tried = std::make_pair(strain, det);
    p.elements.clear();
    if (strain == StrainSet::Full)
      p.elements.insert(p.elements.end(), all_elements.begin(), all_elements.begin() + long(first_det));
    if (strain == StrainSet::NoFlip)
      for (size_t k = 0; k < first_det; ++k) {
        ProjElement e = all_elements[k];
        e.upper = false;
        e.s_min *= kNoFlipFraction;  // s_min > 0 (validated), so det F > 0 is kept
        p.elements.push_back(e);
      }
    if (det) p.elements.insert(p.elements.end(), all_elements.begin() + long(first_det), all_elements.end());
    // A later detection iteration adds a few contacts to the same problem: its zones start at the
    // size the last iteration grew them to (project_local's zone_memory). The full 80-step
    // ball_three_layers run: 25% fewer ipm iterations, the same detection iterations per step.
    if (zones_level_ != level_) zones_.clear();
    zones_level_ = level_;
    int zones = 0;
    sr = project_local(p, *solver_, settings_, local_, xs, &zones, &zones_);
    r.zones += zones;
    r.solver_iterations += sr.iterations;
    ok = accepted(sr.status) && rows_met(p, first_contact, xs, def_.thickness);
    if (ok) {
      if (level_ > 0) r.message = std::string(lv.note) + " from iteration " + std::to_string(r.iterations);
      break;
    }
  }
  if (!ok) {
    r.message = "projection " + std::string(to_string(sr.status)) + ": " +
                (accepted(sr.status) ? "contact constraints unmet (" + sr.message + ")" : sr.message);
    return false;
  }
  x = xs.topRows(n);
  return true;
}

bool CollisionHandler::project_iiz(const Model& model, const Points& target, const std::vector<Contact>& contacts,
                                   Points& x, CollisionReport& r) {
  // Harmon et al. 2008: each impact zone (the pairs' points, merged through shared points) is
  // projected onto its pairs' linear constraints, nothing else
  ProjectionProblem p;
  p.mass = model.mass;
  p.target = target;
  p.fixed.assign(model.pinned.begin(), model.pinned.end());
  for (const Contact& c : contacts) p.rows.push_back(contact_row(c));
  int zones = 0;
  Points xs;
  const SolveReport sr = project_local(p, *solver_, settings_, local_, xs, &zones);
  r.zones += zones;
  r.solver_iterations += sr.iterations;
  if (accepted(sr.status) && !rows_met(p, 0, xs, def_.thickness)) {
    r.message = "projection " + std::string(to_string(sr.status)) + ": contact constraints unmet (" + sr.message + ")";
    return false;
  }
  if (sr.status != SolveStatus::Optimal)
    r.message = std::string("projection ") + to_string(sr.status) + ": " + sr.message;
  if (accepted(sr.status)) x = xs;
  return accepted(sr.status);
}

bool CollisionHandler::failsafe(const Model& model, const Points& x0, Points& x, const std::vector<Pose>& p0,
                                const std::vector<Pose>& p1, std::vector<Contact> contacts, CollisionReport& r) {
  // Rigid impact zones (Provot 1997, Bridson et al. 2002): the points of touching pairs, merged,
  // move as one rigid body with the zone's momentum; a zone that touches an obstacle moves with it.
  const int n = model.num_vertices(), nob = int(model.obstacles.size());
  const Points desired = x;
  UnionFind uf(n + nob);
  std::vector<char> involved(n, 0);
  auto join = [&](const std::vector<Contact>& cs) {
    for (const Contact& c : cs) {
      int first = -1;
      for (const ContactPoint& q : c.p)
        if (q.vertex >= 0) {
          involved[q.vertex] = 1;
          if (first < 0) first = q.vertex;
          uf.unite(q.vertex, first);
        }
      if (first >= 0 && c.obstacle >= 0) uf.unite(first, n + c.obstacle);
    }
  };
  join(contacts);
  r.failsafe = true;
  const DetectOptions det{def_.thickness / 2, def_.thickness, def_.self};
  for (int pass = 0; pass < 100; ++pass) {
    std::map<int, std::vector<int>> zones;
    for (int v = 0; v < n; ++v)
      if (involved[v]) zones[uf.find(v)].push_back(v);
    r.failsafe_zones = int(zones.size());
    for (auto& [root, vs] : zones) {
      int obstacle = -1;
      for (int k = 0; k < nob && obstacle < 0; ++k)
        if (uf.find(n + k) == root) obstacle = k;
      if (obstacle >= 0) {
        const Pose& a = p0[obstacle];
        const Pose& b = p1[obstacle];
        for (int v : vs)
          if (!model.pinned[v]) x.row(v) = b.apply(a.R.transpose() * (Vec3(x0.row(v)) - a.t)).transpose();
        continue;
      }
      double M = 0;
      Vec3 c0 = Vec3::Zero(), d = Vec3::Zero();
      for (int v : vs) {
        M += model.mass[v];
        c0 += model.mass[v] * Vec3(x0.row(v));
        d += model.mass[v] * Vec3(desired.row(v) - x0.row(v));
      }
      c0 /= M;
      d /= M;
      Vec3 L = Vec3::Zero();
      Mat3 I = Mat3::Zero();
      for (int v : vs) {
        const Vec3 q = Vec3(x0.row(v)) - c0;
        L += model.mass[v] * q.cross(Vec3(desired.row(v) - x0.row(v)) - d);
        I += model.mass[v] * (q.squaredNorm() * Mat3::Identity() - q * q.transpose());
      }
      const Vec3 w = I.completeOrthogonalDecomposition().solve(L);
      const Mat3 R = w.norm() > 0 ? Mat3(Eigen::AngleAxisd(w.norm(), w.normalized())) : Mat3::Identity();
      for (int v : vs)
        if (!model.pinned[v]) x.row(v) = (c0 + d + R * (Vec3(x0.row(v)) - c0)).transpose();
    }
    const auto t = clock_type::now();
    const std::vector<Contact> found = detect_contacts(model, geom_, x0, x, p0, p1, det);
    r.ccd_s += since(t);
    if (found.empty()) return true;
    join(found);
  }
  return false;
}

void CollisionHandler::handle(const Model& model, const Points& x0, Points& x, const std::vector<Pose>& p0,
                              const std::vector<Pose>& p1, CollisionReport& r) {
  const auto start = clock_type::now();
  r = CollisionReport{};
  r.active = true;
  level_ = def_.with_strain ? 0 : kFirstLevelWithoutStrain;
  zones_level_ = -1;  // no zones carried over from the last step (project_sdp clears them)
  r.solver = def_.response;
  const Points target = x;
  const DetectOptions det{def_.thickness / 2, def_.thickness, def_.self};
  std::vector<Contact> all, pending;
  ContactIndex seen;
  std::string why;  // why the loop ended with contacts
  for (int it = 0;; ++it) {
    const auto t = clock_type::now();
    std::vector<Contact> found = detect_contacts(model, geom_, x0, x, p0, p1, det);
    r.ccd_s += since(t);
    if (found.empty()) break;
    if (it == def_.max_iterations) {
      why =
          std::to_string(found.size()) + " contacts left after " + std::to_string(def_.max_iterations) + " iterations";
      pending = std::move(found);
      break;
    }
    r.detected += int(found.size());
    r.iterations += 1;
    add_new(all, found, seen);
    const bool ok =
        def_.response == "iiz" ? project_iiz(model, target, all, x, r) : project_sdp(model, x0, target, all, x, r);
    if (!ok) {  // no projection meets every constraint: the fail-safe takes over from here
      why = r.message + " in iteration " + std::to_string(r.iterations);
      const auto t2 = clock_type::now();
      pending = detect_contacts(model, geom_, x0, x, p0, p1, det);
      r.ccd_s += since(t2);
      break;
    }
  }
  if (!pending.empty()) {
    if (!def_.failsafe) {
      r.error = why + " (collisions.failsafe is off)";
    } else {
      all.insert(all.end(), pending.begin(), pending.end());
      const bool cleared = failsafe(model, x0, x, p0, p1, std::move(all), r);
      r.message = "rigid impact zones (" + why + ")" + (cleared ? "" : ": they did not clear every contact");
    }
  }
  // the independent check: every pair over the whole step, from the start to the final positions
  const auto t = clock_type::now();
  const DetectOptions check{0.0, 0.0, def_.self};
  r.remaining = int(detect_contacts(model, geom_, x0, x, p0, p1, check).size());
  r.ccd_s += since(t);
  if (r.remaining > 0 && !def_.allow_remaining && r.error.empty())
    r.error = std::to_string(r.remaining) + " contacts remain after the response" +
              (r.message.empty() ? "" : " (" + r.message + ")");
  r.response_s = since(start) - r.ccd_s;
}

}  // namespace taut
