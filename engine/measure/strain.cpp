#include "engine/measure/strain.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace taut {

Vec2 singular_values(const Mat32& F) {
  // eigenvalues of the 2x2 F^T F in closed form
  const Mat2 C = F.transpose() * F;
  const double tr = C.trace(), det = C.determinant();
  const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  const double l1 = std::max(0.0, 0.5 * tr - disc), l2 = std::max(0.0, 0.5 * tr + disc);
  return {std::sqrt(l1), std::sqrt(l2)};
}

Vec3 singular_values(const Mat3& F) {
  Vec3 s = Eigen::JacobiSVD<Mat3>(F).singularValues();
  std::sort(s.data(), s.data() + 3);
  return s;
}

double limit_violation(const MaterialDef& m, const ElementStrain& s) {
  if (m.anisotropic) {
    const AnisotropicLimits& a = *m.anisotropic;
    return std::max({0.0, a.warp[0] - s.warp, s.warp - a.warp[1], a.weft[0] - s.weft, s.weft - a.weft[1],
                     std::abs(s.shear) - a.shear});
  }
  if (!m.strain_limits) return 0.0;
  return std::max({0.0, s.sigma_max - (*m.strain_limits)[1], (*m.strain_limits)[0] - s.sigma_min});
}

void measure_threads(const Mat32& F, const Vec2& warp, ElementStrain& s) {
  const Vec2 weft(-warp.y(), warp.x());
  s.warp = (F * warp).norm();
  s.weft = (F * weft).norm();
  // S = sqrt(C) of the 2x2 C = F^T F in closed form: (C + sqrt(det C) I) / sqrt(tr C + 2 sqrt(det C))
  const Mat2 C = F.transpose() * F;
  const double r = std::sqrt(std::max(0.0, C.determinant()));
  const double d = std::sqrt(std::max(0.0, C.trace() + 2.0 * r));
  s.shear = d > 0 ? warp.dot((C + r * Mat2::Identity()) * weft) / d : 0.0;
}

Points triangle_normals(const Model& model, const Points& x) {
  Points n(model.tris.size(), 3);
  for (size_t e = 0; e < model.tris.size(); ++e) {
    const auto& v = model.tris[e].v;
    const Vec3 a = x.row(v[0]), b = x.row(v[1]), c = x.row(v[2]);
    n.row(e) = (b - a).cross(c - a).normalized().transpose();
  }
  return n;
}

void measure_strain(const Model& model, const Points& x, const Points& tri_reference, std::vector<ElementStrain>& tris,
                    std::vector<ElementStrain>& tets, StrainStats& stats) {
  tris.resize(model.tris.size());
  tets.resize(model.tets.size());
  const bool have_ref = tri_reference.rows() == Eigen::Index(model.tris.size());
#pragma omp parallel for schedule(static) if (model.tris.size() > 20000)
  for (int e = 0; e < int(model.tris.size()); ++e) {
    const auto& el = model.tris[e];
    const Vec3 a = x.row(el.v[0]), b = x.row(el.v[1]), c = x.row(el.v[2]);
    const Mat32 F = triangle_F(a, b, c, el.rest.Dm_inv);
    const Vec2 s = singular_values(F);
    const bool flipped = have_ref && (b - a).cross(c - a).dot(tri_reference.row(e).transpose()) <= 0;
    tris[e] = {s[0], s[1], flipped};
    if (model.materials[el.material].anisotropic) measure_threads(F, el.warp, tris[e]);
  }
#pragma omp parallel for schedule(static) if (model.tets.size() > 20000)
  for (int e = 0; e < int(model.tets.size()); ++e) {
    const auto& el = model.tets[e];
    const Mat3 F = tet_F(x.row(el.v[0]), x.row(el.v[1]), x.row(el.v[2]), x.row(el.v[3]), el.rest.Dm_inv);
    const Vec3 s = singular_values(F);
    tets[e] = {s[0], s[2], F.determinant() <= 0};
  }

  stats = StrainStats{};
  stats.max_sigma = -std::numeric_limits<double>::infinity();
  stats.min_sigma = std::numeric_limits<double>::infinity();
  bool limited = false;
  double violation = 0;
  auto visit = [&](const ElementStrain& s, int material) {
    stats.max_sigma = std::max(stats.max_sigma, s.sigma_max);
    stats.min_sigma = std::min(stats.min_sigma, s.sigma_min);
    stats.flipped += s.flipped;
    if (model.materials[material].strain_limits) {
      limited = true;
      violation = std::max(violation, limit_violation(model.materials[material], s));
    }
  };
  for (size_t e = 0; e < tris.size(); ++e) {
    visit(tris[e], model.tris[e].material);
    if (!model.materials[model.tris[e].material].anisotropic) continue;
    const ElementStrain& s = tris[e];
    if (!stats.threads) stats.threads = std::array<double, 3>{s.warp, s.warp, 0.0};
    auto& t = *stats.threads;
    t = {std::min({t[0], s.warp, s.weft}), std::max({t[1], s.warp, s.weft}), std::max(t[2], std::abs(s.shear))};
  }
  for (size_t e = 0; e < tets.size(); ++e) visit(tets[e], model.tets[e].material);
  if (tris.empty() && tets.empty()) stats.max_sigma = stats.min_sigma = 1.0;
  if (limited) stats.max_violation = violation;
}

}  // namespace taut
