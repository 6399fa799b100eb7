#include "engine/projection/strain_problem.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "engine/dynamics/energies.hpp"

namespace taut {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

ProjElement triangle_element(int i, int j, int k, int aux, const Mat2& Dm_inv, const Vec3& normal0, double s_min,
                             double s_max) {
  ProjElement e;
  e.v = {i, j, k, aux};
  e.G.setZero();
  e.G.block<1, 2>(1, 0) = Dm_inv.row(0);
  e.G.block<1, 2>(2, 0) = Dm_inv.row(1);
  e.G.block<1, 2>(0, 0) = -(Dm_inv.row(0) + Dm_inv.row(1));
  e.G(3, 2) = 1.0;
  e.G(0, 2) = -1.0;
  e.s_min = s_min;
  e.s_max = s_max;
  e.triangle = true;
  e.normal0 = normal0;
  return e;
}

ProjElement tet_element(const std::array<int, 4>& v, const Mat3& Dm_inv, double s_min, double s_max) {
  ProjElement e;
  e.v = v;
  e.G.bottomRows<3>() = Dm_inv;
  e.G.row(0) = -Dm_inv.colwise().sum();
  e.s_min = s_min;
  e.s_max = s_max;
  return e;
}

ProjElement directional_element(const ProjElement& tri, const Vec2& d, double s_max) {
  ProjElement e;
  e.v = {tri.v[0], tri.v[1], tri.v[2], tri.v[0]};  // the auxiliary point plays no part
  e.G.setZero();
  for (int a = 0; a < 3; ++a) e.G(a, 0) = tri.G.block<1, 2>(a, 0).dot(d);
  e.s_max = s_max;
  e.lower = false;
  e.directional = true;
  e.source = tri.source;
  return e;
}

LinearRow frame_row(const ProjElement& tri, FrameRow::Kind kind, const Vec2& d, std::array<int, 3> signs, double lo,
                    double hi) {
  LinearRow r;
  FrameRow f;
  f.v = {tri.v[0], tri.v[1], tri.v[2], tri.v[0]};  // F2 does not see the auxiliary point
  f.G = tri.G;
  f.G.row(3).setZero();
  f.kind = kind;
  f.d << d, 0.0;
  f.signs = signs;
  r.frame = f;
  r.lo = lo;
  r.hi = hi;
  return r;
}

ProjectionProblem strain_problem(const Model& model, int mesh, const Points& x_start, const Points& candidate,
                                 double aux_mass) {
  const MeshInfo& mi = model.meshes.at(mesh);
  const MaterialDef& mat = model.materials.at(mi.material);
  if (!mat.strain_limits) throw std::invalid_argument("mesh '" + mi.name + "' has no strain limits");
  const auto [lo, hi] = *mat.strain_limits;
  const int first = mi.first_vertex, nv = mi.num_vertices;
  int ntri = 0;
  for (const auto& t : model.tris) ntri += t.mesh == mesh ? 1 : 0;
  ProjectionProblem p;
  const int n = nv + ntri;
  p.mass.resize(n);
  p.target.resize(n, 3);
  p.fixed.assign(n, 0);
  p.fallback.resize(n, 3);
  for (int i = 0; i < nv; ++i) {
    p.mass[i] = model.mass[first + i];
    p.target.row(i) = candidate.row(first + i);
    p.fallback.row(i) = x_start.row(first + i);
    p.fixed[i] = model.pinned[first + i];
  }
  int aux = nv;
  for (size_t t = 0; t < model.tris.size(); ++t) {
    const TriElement& te = model.tris[t];
    if (te.mesh != mesh) continue;
    const Vec3 a = x_start.row(te.v[0]), b = x_start.row(te.v[1]), c = x_start.row(te.v[2]);
    Vec3 n0 = (b - a).cross(c - a);
    n0 = n0.norm() > 0 ? Vec3(n0.normalized()) : Vec3::UnitZ();
    ProjElement e =
        triangle_element(te.v[0] - first, te.v[1] - first, te.v[2] - first, aux, te.rest.Dm_inv, n0, lo, hi);
    e.source = int(t);
    // the triangle's own mass (its vertices' lumped masses also carry their other triangles)
    const double m = model.materials[te.material].cloth.density * te.rest.area;
    p.mass[aux] = aux_mass * m / 3.0;
    p.target.row(aux) = candidate.row(te.v[0]) + n0.transpose();
    p.fallback.row(aux) = x_start.row(te.v[0]) + n0.transpose();
    p.elements.push_back(e);
    if (mat.anisotropic) {
      // the threads: |F a| and |F b| at most their upper limits (exact LMIs); their lower limits
      // and the shear as frame rows, each implying its limit whatever frame it was built in (FrameRow)
      const AnisotropicLimits& al = *mat.anisotropic;
      const Vec2 wa = te.warp, wb(-te.warp.y(), te.warp.x());
      p.elements.push_back(directional_element(e, wa, al.warp[1]));
      p.elements.push_back(directional_element(e, wb, al.weft[1]));
      const std::string at = "triangle " + std::to_string(t);
      p.rows.push_back(frame_row(e, FrameRow::Kind::Stretch, wa, {1, 1, 1}, al.warp[0], kInf));
      p.rows.back().label = at + " warp";
      p.rows.push_back(frame_row(e, FrameRow::Kind::Stretch, wb, {1, 1, 1}, al.weft[0], kInf));
      p.rows.back().label = at + " weft";
      for (const Vec2& bias : {Vec2((wa + wb) / std::sqrt(2.0)), Vec2((wa - wb) / std::sqrt(2.0))})
        for (int g = 0; g < 8; ++g) {
          const std::array<int, 3> signs{g & 1 ? -1 : 1, g & 2 ? -1 : 1, g & 4 ? -1 : 1};
          p.rows.push_back(frame_row(e, FrameRow::Kind::Bias, bias, signs, -kInf, al.shear));
          p.rows.back().label = at + " shear";
        }
    }
    ++aux;
  }
  // frame rows start linearised about the targets (project() moves them with every round)
  for (LinearRow& r : p.rows)
    if (r.frame) update_frame_row(r, p.target);
  for (size_t t = 0; t < model.tets.size(); ++t) {
    const TetElement& te = model.tets[t];
    if (te.mesh != mesh) continue;
    ProjElement e =
        tet_element({te.v[0] - first, te.v[1] - first, te.v[2] - first, te.v[3] - first}, te.rest.Dm_inv, lo, hi);
    e.source = int(t);
    p.elements.push_back(e);
  }
  for (size_t k = 0; k < model.glue.size(); ++k) {
    const GlueDef& g = model.glue[k];
    if (g.mesh != mesh) continue;
    LinearRow r = glue_row(g.a, g.b, g.normal, g.d_min, g.d_max);
    r.label = "glue " + std::to_string(k + 1);
    p.rows.push_back(r);
  }
  return p;
}

// Below this many elements the metric is built on one thread (a parallel region costs more).
constexpr long kParallelMetric = 256;

std::vector<MetricBlock> elastic_metric(const Model& model, int mesh, const Points& x) {
  const MeshInfo& mi = model.meshes.at(mesh);
  const int first = mi.first_vertex;
  const double h2 = model.dt * model.dt;
  std::vector<int> tris, tets;
  for (size_t i = 0; i < model.tris.size(); ++i)
    if (model.tris[i].mesh == mesh) tris.push_back(int(i));
  for (size_t i = 0; i < model.tets.size(); ++i)
    if (model.tets[i].mesh == mesh) tets.push_back(int(i));
  const long nt = long(tris.size()), nk = long(tets.size());
  std::vector<MetricBlock> out(size_t(nt + nk));
  // (each block is a projected Hessian, some microseconds: 45 ms a step on 18,432 triangles)
#pragma omp parallel for schedule(static) if (nt + nk > kParallelMetric)
  for (long j = 0; j < nt + nk; ++j) {
    MetricBlock& b = out[size_t(j)];
    if (j < nt) {
      const TriElement& te = model.tris[size_t(tris[size_t(j)])];
      const Vec3 q[3] = {x.row(te.v[0]).transpose(), x.row(te.v[1]).transpose(), x.row(te.v[2]).transpose()};
      Mat9 H;
      membrane_energy(q, te.rest, model.membrane[te.material], nullptr, &H, true);
      b.v = {te.v[0] - first, te.v[1] - first, te.v[2] - first, -1};
      b.K.topLeftCorner<9, 9>() = h2 * 0.5 * (H + H.transpose());
    } else {
      const TetElement& te = model.tets[size_t(tets[size_t(j - nt)])];
      Vec3 q[4];
      for (int a = 0; a < 4; ++a) q[a] = x.row(te.v[a]).transpose();
      Mat12 H;
      tet_energy(q, te.rest, model.elastic[te.material], nullptr, &H);
      project_psd(H);
      b.v = {te.v[0] - first, te.v[1] - first, te.v[2] - first, te.v[3] - first};
      b.K = h2 * 0.5 * (H + H.transpose());
    }
  }
  return out;
}

LinearRow glue_row(int i, int j, const Vec3& n, double d_min, double d_max) {
  LinearRow r;
  r.terms = {{i, n}, {j, -n}};
  r.lo = d_min;
  r.hi = d_max;
  return r;
}

}  // namespace taut
