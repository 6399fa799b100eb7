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

MeshTopology mesh_topology(int num_vertices, const Tris& tris, const Edges& edges) {
  MeshTopology o;
  o.vertex_owner.assign(size_t(num_vertices), -1);
  o.edge_owner.assign(edges.size(), -1);
  o.face_edges.resize(size_t(tris.rows()));
  std::vector<int> index(edges.size());  // edges in sorted order (unique_edges gives them sorted)
  for (size_t i = 0; i < index.size(); ++i) index[i] = int(i);
  if (!std::is_sorted(edges.begin(), edges.end()))
    std::sort(index.begin(), index.end(), [&](int p, int q) { return edges[size_t(p)] < edges[size_t(q)]; });
  for (int f = 0; f < int(tris.rows()); ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = tris(f, k), w = tris(f, (k + 1) % 3);
      if (o.vertex_owner[size_t(v)] < 0) o.vertex_owner[size_t(v)] = f;
      const std::array<int, 2> key{std::min(v, w), std::max(v, w)};
      const auto it = std::lower_bound(index.begin(), index.end(), key,
                                       [&](int e, const std::array<int, 2>& k2) { return edges[size_t(e)] < k2; });
      const int e = it != index.end() && edges[size_t(*it)] == key ? *it : -1;
      o.face_edges[size_t(f)][size_t(k)] = e;
      if (e >= 0 && o.edge_owner[size_t(e)] < 0) o.edge_owner[size_t(e)] = f;
    }
  o.orphan_vertices = std::find(o.vertex_owner.begin(), o.vertex_owner.end(), -1) != o.vertex_owner.end();
  o.orphan_edges = std::find(o.edge_owner.begin(), o.edge_owner.end(), -1) != o.edge_owner.end();
  return o;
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
  nodes[id].first = first;
  nodes[id].count = count;
  // depth is capped so the query stack (128) cannot overflow: a median split halves count, so this is slack
  if (count <= 4 || depth >= 60) return id;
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

namespace {

// Every pair of items, one from each tree's subtree (or two of one tree with `a == b`), whose boxes
// overlap: leaf(i, j) for each pair of items once, i < j within one tree. The node pairs are
// shared among threads from a frontier a few levels down; leaf writes to its thread's `Out`.
template <class Out, class Leaf>
void overlapping_items(const Bvh& a, const Bvh& b, bool same, std::vector<Out>& outs, Leaf&& leaf) {
  if (a.nodes.empty() || b.nodes.empty()) return;
  struct Job {
    int i, j;
  };
  auto children = [&](const Job& q, std::vector<Job>& push) {
    const Bvh::Node &ni = a.nodes[size_t(q.i)], &nj = b.nodes[size_t(q.j)];
    if (same && q.i == q.j) {  // a node against itself: its children against themselves and each other
      push.push_back({ni.left, ni.left});
      push.push_back({ni.right, ni.right});
      push.push_back({ni.left, ni.right});
    } else if (!b.leaf(q.j) && (a.leaf(q.i) || nj.count > ni.count)) {
      push.push_back({q.i, nj.left});
      push.push_back({q.i, nj.right});
    } else {
      push.push_back({ni.left, q.j});
      push.push_back({ni.right, q.j});
    }
  };
  auto visit = [&](const Job& q, Out& out, std::vector<Job>& push) {
    const Bvh::Node &ni = a.nodes[size_t(q.i)], &nj = b.nodes[size_t(q.j)];
    if (!(same && q.i == q.j) && !overlap(ni.box, nj.box)) return;
    if (a.leaf(q.i) && b.leaf(q.j)) {
      for (int s = ni.first; s < ni.first + ni.count; ++s)
        for (int t = (same && q.i == q.j) ? s + 1 : nj.first; t < nj.first + nj.count; ++t) {
          const int x = a.order[size_t(s)], y = b.order[size_t(t)];
          if (overlap(a.items[size_t(x)], b.items[size_t(y)]))
            leaf(same ? std::min(x, y) : x, same ? std::max(x, y) : y, out);
        }
      return;
    }
    children(q, push);
  };
  // breadth first until there is work for every thread, then depth first per job
  std::vector<Job> frontier{{0, 0}}, next;
  Out serial;
  for (int level = 0; level < 12 && !frontier.empty() && frontier.size() < 256; ++level) {
    next.clear();
    for (const Job& q : frontier) visit(q, serial, next);
    frontier.swap(next);
  }
  outs.push_back(std::move(serial));
  const int n = int(frontier.size());
#pragma omp parallel if (n >= 64)
  {
    Out mine;
    std::vector<Job> stack;
#pragma omp for schedule(dynamic, 4) nowait
    for (int k = 0; k < n; ++k) {
      stack.assign(1, frontier[size_t(k)]);
      while (!stack.empty()) {
        const Job q = stack.back();
        stack.pop_back();
        visit(q, mine, stack);
      }
    }
#pragma omp critical(taut_bvh_pairs)
    outs.push_back(std::move(mine));
  }
}

bool holds(const Tris& tris, int f, int v) { return tris(f, 0) == v || tris(f, 1) == v || tris(f, 2) == v; }

void merge(std::vector<Candidates>& parts, Candidates& c) {
  for (Candidates& p : parts) {
    c.vf.insert(c.vf.end(), p.vf.begin(), p.vf.end());
    c.fv.insert(c.fv.end(), p.fv.begin(), p.fv.end());
    c.ee.insert(c.ee.end(), p.ee.begin(), p.ee.end());
  }
}

}  // namespace

Candidates self_candidates(const SweptMesh& m, double thickness) {
  Candidates c;
  const std::vector<Aabb> vb = vertex_boxes(m, thickness), eb = edge_boxes(m, thickness);
  const Bvh faces(face_boxes(m, thickness));
  const std::vector<Aabb>& fb = faces.items;
  MeshTopology computed;
  const MeshTopology& own = m.topology ? *m.topology : (computed = mesh_topology(int(m.x0.rows()), m.tris, m.edges));
  const Tris& tris = m.tris;
  std::vector<Candidates> parts;
  // one traversal of the face tree against itself, instead of a query per vertex and per edge
  overlapping_items(faces, faces, true, parts, [&](int g, int f, Candidates& out) {
    for (int k = 0; k < 3; ++k) {
      const int v = tris(g, k), w = tris(f, k);
      if (own.vertex_owner[size_t(v)] == g && !holds(tris, f, v) && overlap(vb[size_t(v)], fb[size_t(f)]))
        out.vf.push_back({v, f});
      if (own.vertex_owner[size_t(w)] == f && !holds(tris, g, w) && overlap(vb[size_t(w)], fb[size_t(g)]))
        out.vf.push_back({w, g});
    }
    if (own.orphan_edges) return;
    for (int a : own.face_edges[size_t(g)]) {
      if (a < 0 || own.edge_owner[size_t(a)] != g) continue;
      for (int b : own.face_edges[size_t(f)]) {
        if (b < 0 || own.edge_owner[size_t(b)] != f) continue;
        if (!shares(m.edges[size_t(a)].data(), 2, m.edges[size_t(b)].data(), 2) &&
            overlap(eb[size_t(a)], eb[size_t(b)]))
          out.ee.push_back({std::min(a, b), std::max(a, b)});
      }
    }
  });
  merge(parts, c);
  if (own.orphan_vertices) {  // vertices of no face (a solid's inner ones): a query each, as before
    collect(int(vb.size()), c.vf, [&](int v, std::vector<VfPair>& out) {
      if (own.vertex_owner[size_t(v)] >= 0) return;
      faces.query(vb[size_t(v)], [&](int f) {
        if (!holds(tris, f, v)) out.push_back({v, f});
      });
    });
  }
  if (own.orphan_edges) {  // edges of no face: every edge pair through a tree of edges
    const Bvh edges(eb);
    collect(int(eb.size()), c.ee, [&](int a, std::vector<EePair>& out) {
      edges.query(eb[size_t(a)], [&](int b) {
        if (b > a && !shares(m.edges[size_t(a)].data(), 2, m.edges[size_t(b)].data(), 2)) out.push_back({a, b});
      });
    });
  }
  sort_all(c);
  return c;
}

Candidates obstacle_candidates(const SweptMesh& m, const SweptMesh& o, double thickness) {
  Candidates c;
  const std::vector<Aabb> mv = vertex_boxes(m, thickness), ov = vertex_boxes(o, thickness),
                          me = edge_boxes(m, thickness), oe = edge_boxes(o, thickness);
  const Bvh ofaces(face_boxes(o, thickness)), mfaces(face_boxes(m, thickness));
  MeshTopology mc, oc;
  const MeshTopology& mown = m.topology ? *m.topology : (mc = mesh_topology(int(m.x0.rows()), m.tris, m.edges));
  const MeshTopology& oown = o.topology ? *o.topology : (oc = mesh_topology(int(o.x0.rows()), o.tris, o.edges));
  const bool orphan_edges = mown.orphan_edges || oown.orphan_edges;
  std::vector<Candidates> parts;
  // the mesh's face tree against the obstacle's: a face pair gives its owned vertices and edges' pairs
  overlapping_items(mfaces, ofaces, false, parts, [&](int g, int h, Candidates& out) {
    for (int k = 0; k < 3; ++k) {
      const int v = m.tris(g, k), u = o.tris(h, k);
      if (mown.vertex_owner[size_t(v)] == g && overlap(mv[size_t(v)], ofaces.items[size_t(h)]))
        out.vf.push_back({v, h});
      if (oown.vertex_owner[size_t(u)] == h && overlap(ov[size_t(u)], mfaces.items[size_t(g)]))
        out.fv.push_back({u, g});
    }
    if (orphan_edges) return;
    for (int a : mown.face_edges[size_t(g)]) {
      if (a < 0 || mown.edge_owner[size_t(a)] != g) continue;
      for (int b : oown.face_edges[size_t(h)])
        if (b >= 0 && oown.edge_owner[size_t(b)] == h && overlap(me[size_t(a)], oe[size_t(b)]))
          out.ee.push_back({a, b});
    }
  });
  merge(parts, c);
  if (mown.orphan_vertices)
    collect(int(mv.size()), c.vf, [&](int v, std::vector<VfPair>& out) {
      if (mown.vertex_owner[size_t(v)] < 0) ofaces.query(mv[size_t(v)], [&](int f) { out.push_back({v, f}); });
    });
  if (oown.orphan_vertices)
    collect(int(ov.size()), c.fv, [&](int v, std::vector<VfPair>& out) {
      if (oown.vertex_owner[size_t(v)] < 0) mfaces.query(ov[size_t(v)], [&](int f) { out.push_back({v, f}); });
    });
  if (orphan_edges) {
    const Bvh oedges(oe);
    collect(int(me.size()), c.ee, [&](int a, std::vector<EePair>& out) {
      oedges.query(me[size_t(a)], [&](int b) { out.push_back({a, b}); });
    });
  }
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
