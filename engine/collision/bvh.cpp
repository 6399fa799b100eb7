#include "engine/collision/bvh.hpp"

#include <algorithm>
#include <tuple>

namespace taut {

Edges unique_edges(const Tris& tris) {
  Edges e;
  e.reserve(3 * tris.rows());
  for (int f = 0; f < tris.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = tris(f, k), b = tris(f, (k + 1) % 3);
      e.push_back({std::min(a, b), std::max(a, b)});
    }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

namespace {

// inflating every box by the whole thickness keeps every pair within it, rounding included
Aabb swept(const SweptMesh& m, const int* v, int n, double thickness) {
  Aabb b;
  for (int i = 0; i < n; ++i) {
    grow(b, m.x0.row(v[i]).transpose());
    grow(b, m.x1.row(v[i]).transpose());
  }
  b.lo.array() -= thickness;
  b.hi.array() += thickness;
  return b;
}
bool shares(const int* a, int na, const int* b, int nb) {
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j)
      if (a[i] == b[j]) return true;
  return false;
}
// out += the pairs per_item(i, pairs) finds for every i < n, the items shared among threads;
// sort_all afterwards makes the order independent of how they were shared
template <class Pair, class F>
void collect(int n, std::vector<Pair>& out, F&& per_item) {
#pragma omp parallel if (n >= 1024)
  {
    std::vector<Pair> mine;
#pragma omp for schedule(dynamic, 256) nowait
    for (int i = 0; i < n; ++i) per_item(i, mine);
#pragma omp critical(taut_bvh_collect)
    out.insert(out.end(), mine.begin(), mine.end());
  }
}
void sort_all(Candidates& c) {
  auto vf = [](const VfPair& p, const VfPair& q) { return std::tie(p.vertex, p.face) < std::tie(q.vertex, q.face); };
  auto ee = [](const EePair& p, const EePair& q) { return std::tie(p.a, p.b) < std::tie(q.a, q.b); };
  std::sort(c.vf.begin(), c.vf.end(), vf);
  std::sort(c.fv.begin(), c.fv.end(), vf);
  std::sort(c.ee.begin(), c.ee.end(), ee);
}

}  // namespace

std::vector<Aabb> vertex_boxes(const SweptMesh& m, double thickness) {
  std::vector<Aabb> b(m.x0.rows());
  for (int i = 0; i < int(b.size()); ++i) b[i] = swept(m, &i, 1, thickness);
  return b;
}
std::vector<Aabb> edge_boxes(const SweptMesh& m, double thickness) {
  std::vector<Aabb> b(m.edges.size());
  for (size_t i = 0; i < b.size(); ++i) b[i] = swept(m, m.edges[i].data(), 2, thickness);
  return b;
}
std::vector<Aabb> face_boxes(const SweptMesh& m, double thickness) {
  std::vector<Aabb> b(m.tris.rows());
  for (int i = 0; i < int(b.size()); ++i) b[i] = swept(m, m.tris.row(i).data(), 3, thickness);
  return b;
}

Bvh::Bvh(std::vector<Aabb> boxes) : items(std::move(boxes)) {
  order.resize(items.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  if (!items.empty()) {
    nodes.reserve(2 * items.size());
    build(0, int(items.size()), 0);
  }
}

int Bvh::build(int first, int count, int depth) {
  int id = int(nodes.size());
  nodes.emplace_back();
  Aabb box, centres;
  for (int i = first; i < first + count; ++i) {
    const Aabb& b = items[order[i]];
    grow(box, b.lo);
    grow(box, b.hi);
    grow(centres, 0.5 * (b.lo + b.hi));
  }
  nodes[id].box = box;
  // depth is capped so the query stack (128) cannot overflow: a median split halves count, so this is slack
  if (count <= 4 || depth >= 60) {
    nodes[id].first = first;
    nodes[id].count = count;
    return id;
  }
  int axis;
  (centres.hi - centres.lo).maxCoeff(&axis);
  int mid = first + count / 2;
  std::nth_element(order.begin() + first, order.begin() + mid, order.begin() + first + count, [&](int a, int b) {
    return items[a].lo[axis] + items[a].hi[axis] < items[b].lo[axis] + items[b].hi[axis];
  });
  int l = build(first, mid - first, depth + 1);
  int r = build(mid, first + count - mid, depth + 1);
  nodes[id].left = l;
  nodes[id].right = r;
  return id;
}

Candidates self_candidates(const SweptMesh& m, double thickness) {
  Candidates c;
  std::vector<Aabb> vb = vertex_boxes(m, thickness), eb = edge_boxes(m, thickness);
  const Bvh faces(face_boxes(m, thickness));
  collect(int(vb.size()), c.vf, [&](int v, std::vector<VfPair>& out) {
    faces.query(vb[v], [&](int f) {
      if (!shares(&v, 1, m.tris.row(f).data(), 3)) out.push_back({v, f});
    });
  });
  const Bvh edges(eb);
  collect(int(eb.size()), c.ee, [&](int a, std::vector<EePair>& out) {
    edges.query(eb[a], [&](int b) {
      if (b > a && !shares(m.edges[a].data(), 2, m.edges[b].data(), 2)) out.push_back({a, b});
    });
  });
  sort_all(c);
  return c;
}

Candidates obstacle_candidates(const SweptMesh& m, const SweptMesh& o, double thickness) {
  Candidates c;
  std::vector<Aabb> mv = vertex_boxes(m, thickness), ov = vertex_boxes(o, thickness), me = edge_boxes(m, thickness);
  Bvh ofaces(face_boxes(o, thickness)), mfaces(face_boxes(m, thickness)), oedges(edge_boxes(o, thickness));
  collect(int(mv.size()), c.vf, [&](int v, std::vector<VfPair>& out) {
    ofaces.query(mv[v], [&](int f) { out.push_back({v, f}); });
  });
  collect(int(ov.size()), c.fv, [&](int v, std::vector<VfPair>& out) {
    mfaces.query(ov[v], [&](int f) { out.push_back({v, f}); });
  });
  collect(int(me.size()), c.ee, [&](int a, std::vector<EePair>& out) {
    oedges.query(me[a], [&](int b) { out.push_back({a, b}); });
  });
  sort_all(c);
  return c;
}

Candidates self_candidates_brute(const SweptMesh& m, double thickness) {
  Candidates c;
  std::vector<Aabb> vb = vertex_boxes(m, thickness), eb = edge_boxes(m, thickness), fb = face_boxes(m, thickness);
  for (int v = 0; v < int(vb.size()); ++v)
    for (int f = 0; f < int(fb.size()); ++f)
      if (overlap(vb[v], fb[f]) && !shares(&v, 1, m.tris.row(f).data(), 3)) c.vf.push_back({v, f});
  for (int a = 0; a < int(eb.size()); ++a)
    for (int b = a + 1; b < int(eb.size()); ++b)
      if (overlap(eb[a], eb[b]) && !shares(m.edges[a].data(), 2, m.edges[b].data(), 2)) c.ee.push_back({a, b});
  sort_all(c);
  return c;
}

Candidates obstacle_candidates_brute(const SweptMesh& m, const SweptMesh& o, double thickness) {
  Candidates c;
  std::vector<Aabb> mv = vertex_boxes(m, thickness), ov = vertex_boxes(o, thickness);
  std::vector<Aabb> mf = face_boxes(m, thickness), of = face_boxes(o, thickness);
  std::vector<Aabb> me = edge_boxes(m, thickness), oe = edge_boxes(o, thickness);
  for (int v = 0; v < int(mv.size()); ++v)
    for (int f = 0; f < int(of.size()); ++f)
      if (overlap(mv[v], of[f])) c.vf.push_back({v, f});
  for (int v = 0; v < int(ov.size()); ++v)
    for (int f = 0; f < int(mf.size()); ++f)
      if (overlap(ov[v], mf[f])) c.fv.push_back({v, f});
  for (int a = 0; a < int(me.size()); ++a)
    for (int b = 0; b < int(oe.size()); ++b)
      if (overlap(me[a], oe[b])) c.ee.push_back({a, b});
  sort_all(c);
  return c;
}

}  // namespace taut
