#include "engine/step/explain.hpp"
#include "engine/step/format.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <queue>

namespace taut {

namespace {

// Pinned vertices whose pairs are checked along the mesh; with more, the pairs are pre-filtered
// by their straight rest distance (a lower bound of the path) and only the worst sources searched.
constexpr size_t kMaxSources = 32;

// Shortest distances along the rest mesh's edges from `source` (local vertex indices).
std::vector<double> edge_distances(const std::vector<std::vector<std::pair<int, double>>>& adj, int source) {
  std::vector<double> d(adj.size(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
  d[size_t(source)] = 0;
  q.push({0.0, source});
  while (!q.empty()) {
    const auto [dv, v] = q.top();
    q.pop();
    if (dv > d[size_t(v)]) continue;
    for (const auto& [w, len] : adj[size_t(v)])
      if (dv + len < d[size_t(w)]) {
        d[size_t(w)] = dv + len;
        q.push({d[size_t(w)], w});
      }
  }
  return d;
}

}  // namespace

std::string explain_pins(const Model& model, int mesh, const ProjectionProblem& p, double slack) {
  const MeshInfo& mi = model.meshes[size_t(mesh)];
  const MaterialDef& mat = model.materials[size_t(mi.material)];
  if (!mat.strain_limits || mi.kind != MaterialKind::Cloth) return "";
  const double s_max = (*mat.strain_limits)[1];
  const int n = mi.num_vertices;
  auto rest = [&](int v) { return Vec3(model.X.row(mi.first_vertex + v).transpose()); };
  auto asked = [&](int v) { return Vec3(p.target.row(v).transpose()); };
  std::vector<int> pinned;
  for (int v = 0; v < n && v < p.num_points(); ++v)
    if (p.fixed[size_t(v)]) pinned.push_back(v);
  if (pinned.size() < 2) return "";
  // sources: the pinned vertices of the pairs whose straight ratio is largest
  std::vector<std::pair<double, int>> worst_of(pinned.size(), {0.0, 0});
  for (size_t i = 0; i < pinned.size(); ++i)
    for (size_t j = i + 1; j < pinned.size(); ++j) {
      const double r0 = (rest(pinned[i]) - rest(pinned[j])).norm();
      if (!(r0 > 0)) continue;
      const double ratio = (asked(pinned[i]) - asked(pinned[j])).norm() / r0;
      worst_of[i].first = std::max(worst_of[i].first, ratio);
      worst_of[j].first = std::max(worst_of[j].first, ratio);
    }
  for (size_t i = 0; i < pinned.size(); ++i) worst_of[i].second = pinned[i];
  std::sort(worst_of.begin(), worst_of.end(), std::greater<>());
  const double reach = s_max * (1 - slack);
  if (worst_of.empty() || worst_of.front().first <= reach) return "";  // no pair, even straight
  std::vector<std::vector<std::pair<int, double>>> adj(static_cast<size_t>(n));
  for (Eigen::Index f = 0; f < mi.surface.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = mi.surface(f, k) - mi.first_vertex, b = mi.surface(f, (k + 1) % 3) - mi.first_vertex;
      const double len = (rest(a) - rest(b)).norm();
      adj[size_t(a)].push_back({b, len});
      adj[size_t(b)].push_back({a, len});
    }
  double best = 0, best_asked = 0, best_path = 0;
  int ba = -1, bb = -1;
  for (size_t s = 0; s < std::min(kMaxSources, worst_of.size()) && worst_of[s].first > reach; ++s) {
    const int a = worst_of[s].second;
    const std::vector<double> d = edge_distances(adj, a);
    for (int b : pinned) {
      if (b == a || !std::isfinite(d[size_t(b)]) || !(d[size_t(b)] > 0)) continue;
      const double want = (asked(a) - asked(b)).norm(), allowed = s_max * d[size_t(b)];
      if (want > allowed * (1 - slack) && want / allowed > best) {
        best = want / allowed;
        best_asked = want;
        best_path = d[size_t(b)];
        ba = a;
        bb = b;
      }
    }
  }
  if (ba < 0) return "";
  std::map<int, std::string> group;  // global vertex -> pin group name
  for (const PinGroup& g : model.pins)
    for (int v : g.vertices) group[v] = g.name;
  auto name = [&](int v) {
    const auto it = group.find(mi.first_vertex + v);
    return (it == group.end() ? std::string("a fixed point") : "pin '" + it->second + "'") + " (vertex " +
           std::to_string(v) + ")";
  };
  const bool beyond = best > 1;
  return name(ba) + " and " + name(bb) + " are asked to be " + format_g(best_asked, 4) +
         " m apart; the strain limits allow at most " + format_g(s_max * best_path, 4) + " m (s_max " +
         format_g(s_max, 4) + " times their " + format_g(best_path, 4) + " m along the rest mesh)" +
         (beyond ? "" : ": at the limit, where nothing but the straight line is left");
}

}  // namespace taut
