#include "engine/collision/failsafe.hpp"

#include <Eigen/Geometry>
#include <map>

#include "engine/timer.hpp"
#include "engine/union_find.hpp"

namespace taut {

namespace {
// Passes of merging and detection before the fail-safe gives up; zones only grow, so far fewer
// are needed in practice (a zone swallows its neighbours within a few passes).
constexpr int kMaxPasses = 100;
}  // namespace

bool rigid_impact_zones(const Model& model, const CollisionGeometry& geom, const DetectOptions& det, const Points& x0,
                        Points& x, const std::vector<Pose>& p0, const std::vector<Pose>& p1,
                        const std::vector<Contact>& contacts, CollisionReport& r) {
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
  for (int pass = 0; pass < kMaxPasses; ++pass) {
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
    const Stopwatch clock;
    const std::vector<Contact> found = detect_contacts(model, geom, x0, x, p0, p1, det);
    const double took = clock.seconds();
    r.ccd_s += took;
    r.detection_s += took;
    r.detection_passes += 1;
    if (found.empty()) return true;
    join(found);
  }
  return false;
}

}  // namespace taut
