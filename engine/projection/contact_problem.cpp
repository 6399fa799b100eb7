#include "engine/projection/contact_problem.hpp"

#include <cmath>
#include <limits>

#include "engine/projection/strain_problem.hpp"

namespace taut {

namespace {

// A pair keeps its side only when it meets inside the face (inside both edges): every barycentric
// weight but the vertex's at least this (a vertex may pass the face's plane beside the face, and
// edges their lines beside the edges).
constexpr double kInteriorWeight = 0.1;
// A pair this flat at the start (|det| relative to the cube of its mean edge) has no side to keep.
constexpr double kFlatDeterminant = 1e-6;
// The determinant's frame is taken with the pair moved apart to this multiple of its gap, so that
// the moved-apart configuration meets the row with room to spare.
constexpr double kFramePush = 1.5;

// where a contact point is at the start of the step
Vec3 start_position(const ContactPoint& p, const Points& x0) {
  return p.vertex >= 0 ? Vec3(x0.row(p.vertex).transpose()) : p.start;
}

}  // namespace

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
  if (std::abs(det) < kFlatDeterminant * L * L * L) return std::nullopt;  // nearly flat at the start: no side to keep
  // The frame: from the start, with the pair moved apart along its normal until the row holds
  // with room to spare. For a flat pair the subset (R^T F + F^T R) / 2 >= 0 is thin, and with the
  // start's own frame it may not reach as far as the row asks; with this frame the moved-apart
  // configuration meets both, so the pair alone is always feasible.
  double h0 = 0;
  for (int k = 0; k < 4; ++k) h0 += c.w[k] * c.normal.dot(s[k]);
  const double push = std::max(0.0, kFramePush * c.gap - h0);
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

ContactProblem strain_and_contacts_problem(const Model& model, const Points& x0, const Points& target,
                                           const std::vector<Contact>& contacts) {
  ContactProblem out;
  ProjectionProblem& p = out.problem;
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
      if (row.frame)
        for (int& a : row.frame->v) a = global(a);
      p.rows.push_back(row);
    }
  }
  out.first_det = p.elements.size();
  out.first_contact = p.rows.size();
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
  return out;
}

ProjectionProblem contact_rows_problem(const Model& model, const Points& target, const std::vector<Contact>& contacts) {
  ProjectionProblem p;
  p.mass = model.mass;
  p.target = target;
  p.fixed.assign(model.pinned.begin(), model.pinned.end());
  for (const Contact& c : contacts) p.rows.push_back(contact_row(c));
  return p;
}

}  // namespace taut
