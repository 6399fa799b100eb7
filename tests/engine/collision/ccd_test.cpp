// CCD (engine/collision/ccd.hpp): hand-made cases, random contacts, the shared labelled queries; the BVH broad
// phase against brute force.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "engine/collision/bvh.hpp"
#include "engine/collision/ccd.hpp"

using namespace taut;
using Quad = std::array<Vec3, 4>;

namespace {

const Vec3 T0(0, 0, 0), T1(1, 0, 0), T2(0, 1, 0);  // the triangle in the plane z = 0
CcdResult vf(const Vec3& p0, const Vec3& p1, double d = 0) {
  CcdOptions o;
  o.thickness = d;
  return vertex_face_ccd({p0, T0, T1, T2}, {p1, T0, T1, T2}, o);
}

}  // namespace

TEST_CASE("ccd: a point through a triangle", "[ccd]") {
  CcdResult r = vf({0.2, 0.2, 1}, {0.2, 0.2, -1});
  REQUIRE(r.hit);
  CHECK(r.t <= 0.5);
  CHECK(r.t > 0.5 - 1e-6);
  CHECK(r.normal.isApprox(Vec3(0, 0, 1), 1e-9));  // the point starts above
  CHECK(r.alpha[0] == 1);
  CHECK(r.alpha[1] == Approx(0.6).margin(1e-6));
  CHECK(r.alpha[2] == Approx(0.2).margin(1e-6));
  CHECK(r.alpha[3] == Approx(0.2).margin(1e-6));
  CcdResult below = vf({0.2, 0.2, -1}, {0.2, 0.2, 1});
  REQUIRE(below.hit);
  CHECK(below.normal.isApprox(Vec3(0, 0, -1), 1e-9));
  CHECK_FALSE(vf({2, 2, 1}, {2, 2, -1}).hit);           // passes beside it
  CHECK_FALSE(vf({0.2, 0.2, 1}, {0.2, 0.2, 0.1}).hit);  // stops short
  // through an edge and through a corner exactly
  CHECK(vf({0.5, 0, 1}, {0.5, 0, -1}).hit);
  CHECK(vf({1, 0, 1}, {1, 0, -1}).hit);
  CHECK_FALSE(vf({1 + 1e-9, 0, 1}, {1 + 1e-9, 0, -1}).hit);
}

TEST_CASE("ccd: a moving triangle sweeps a resting point", "[ccd]") {
  Vec3 p(0.1, 0.1, 0), up(0, 0, 1);
  CcdResult r = vertex_face_ccd({p, T0 + up, T1 + up, T2 + up}, {p, T0 - up, T1 - up, T2 - up});
  REQUIRE(r.hit);
  CHECK(r.t == Approx(0.5).margin(1e-6));
  CHECK(r.normal.isApprox(Vec3(0, 0, -1), 1e-9));  // the point starts below the triangle
}

TEST_CASE("ccd: a pair found within the thickness gets the direction between its nearest points", "[ccd]") {
  // Two nearly parallel edges of stacked layers, the upper one tilted a little out of the layer and
  // less in it: their cross product, (0, -2e-4, 1e-4) normalised, lies mostly in the layers'
  // plane. The pair comes within the thickness with the upper edge straight above the lower one,
  // so the separating direction is -z (from B to A), with the weights of the points above each
  // other.
  const Vec3 a0(0, 0, 0), a1(1, 0, 0);
  const Vec3 b0(0.1, 0, 0.01), b1(0.9, 1e-4, 0.0102);
  const Vec3 down(0, 0, -0.02);
  CcdOptions o;
  o.thickness = 2e-3;
  const CcdResult r = edge_edge_ccd({a0, a1, b0, b1}, {a0, a1, b0 + down, b1 + down}, o);
  REQUIRE(r.hit);
  CHECK(r.normal.z() < -0.999);
  const Vec3 pa = r.alpha[0] * a0 + r.alpha[1] * a1;
  // at the contact time the pair is the thickness apart along the normal (the time is within
  // its tolerance of the earliest contact)
  const Vec3 bt0 = b0 + r.t * down, bt1 = b1 + r.t * down;
  const double h = r.normal.dot(pa - (r.alpha[2] * bt0 + r.alpha[3] * bt1));
  CHECK(h == Approx(2e-3).margin(1e-4));
  // a vertex over a face, found at the thickness: the face's normal, as before
  const CcdResult v = vf({0.2, 0.2, 0.01}, {0.2, 0.2, -0.01}, 2e-3);
  REQUIRE(v.hit);
  CHECK(v.normal.isApprox(Vec3(0, 0, 1), 1e-9));
}

TEST_CASE("ccd: edges crossing, parallel, collinear", "[ccd]") {
  Vec3 a0(0, 0, 0), a1(1, 0, 0);
  CcdResult r = edge_edge_ccd({a0, a1, {0.5, -1, 1}, {0.5, 1, 1}}, {a0, a1, {0.5, -1, -1}, {0.5, 1, -1}});
  REQUIRE(r.hit);
  CHECK(r.t == Approx(0.5).margin(1e-6));
  CHECK(r.t <= 0.5);
  CHECK(r.normal.z() < -0.999);  // n . (A - B) >= 0 at the start, B starting above
  CHECK(r.alpha[1] == Approx(0.5).margin(1e-6));
  CHECK(r.alpha[3] == Approx(0.5).margin(1e-6));
  // skew edges that pass over each other without touching
  CHECK_FALSE(edge_edge_ccd({a0, a1, {2, -1, 1}, {2, 1, 1}}, {a0, a1, {2, -1, -1}, {2, 1, -1}}).hit);

  // parallel edges: one falls onto the other, or stops short
  CcdResult p = edge_edge_ccd({a0, a1, {0, 1, 0}, {1, 1, 0}}, {a0, a1, {0, -1, 0}, {1, -1, 0}});
  REQUIRE(p.hit);
  CHECK(p.t == Approx(0.5).margin(1e-6));
  CHECK(p.normal.y() < -0.999);  // B starts at +y of A: n . (A - B) >= 0
  CHECK_FALSE(edge_edge_ccd({a0, a1, {0, 1, 0}, {1, 1, 0}}, {a0, a1, {0, 0.5, 0}, {1, 0.5, 0}}).hit);

  // collinear edges sliding along their line: overlap, end-to-end contact at t = 1, stopping short
  CHECK(edge_edge_ccd({a0, a1, {2, 0, 0}, {3, 0, 0}}, {a0, a1, {0.5, 0, 0}, {1.5, 0, 0}}).hit);
  CcdResult touch = edge_edge_ccd({a0, a1, {2, 0, 0}, {3, 0, 0}}, {a0, a1, {1, 0, 0}, {2, 0, 0}});
  REQUIRE(touch.hit);
  CHECK(touch.t > 1 - 1e-6);
  CHECK_FALSE(edge_edge_ccd({a0, a1, {2, 0, 0}, {3, 0, 0}}, {a0, a1, {1.5, 0, 0}, {2.5, 0, 0}}).hit);
}

TEST_CASE("ccd: coplanar sliding", "[ccd]") {
  CcdResult r = vf({-1, 0.2, 0}, {0.5, 0.2, 0});  // enters through the edge x = 0 at t = 2/3
  REQUIRE(r.hit);
  CHECK(r.t <= 2.0 / 3);
  CHECK(r.t > 2.0 / 3 - 1e-6);
  CHECK_FALSE(vf({-1, 2, 0}, {2, 2, 0}).hit);         // in the plane, beside the triangle
  CHECK_FALSE(vf({-1, 0.2, 0}, {-0.1, 0.2, 0}).hit);  // in the plane, stops short
  // coplanar edges sliding across each other
  Vec3 a0(0, 0, 0), a1(1, 0, 0);
  CHECK(edge_edge_ccd({a0, a1, {0.5, 1, 0}, {0.5, 2, 0}}, {a0, a1, {0.5, -0.5, 0}, {0.5, 0.5, 0}}).hit);
  CHECK_FALSE(edge_edge_ccd({a0, a1, {2, 1, 0}, {2, 2, 0}}, {a0, a1, {2, -0.5, 0}, {2, 0.5, 0}}).hit);
}

TEST_CASE("ccd: contact at t = 0 and t = 1, no motion", "[ccd]") {
  CcdResult s = vf({0.2, 0.2, 0}, {0.2, 0.2, -1});  // on the triangle at the start, moving down
  REQUIRE(s.hit);
  CHECK(s.t == 0);
  CHECK(s.normal.z() > 0.999);                     // extrapolated backwards it was above
  CcdResult e = vf({0.2, 0.2, 1}, {0.2, 0.2, 0});  // reaches it exactly at the end
  REQUIRE(e.hit);
  CHECK(e.t > 1 - 1e-6);
  CHECK(e.t <= 1);
  CHECK(vf({0.2, 0.2, 0}, {0.2, 0.2, 0}).hit);              // resting on it
  CHECK(vf({0.5, 0.5, 0}, {0.5, 0.5, 0}).hit);              // resting on its hypotenuse
  CHECK_FALSE(vf({0.2, 0.2, 1e-9}, {0.2, 0.2, 1e-9}).hit);  // resting just above
  CHECK_FALSE(vf({0.6, 0.6, 0}, {0.6, 0.6, 0}).hit);        // resting beside, in the plane
  Vec3 a0(0, 0, 0), a1(1, 0, 0);
  CHECK(edge_edge_ccd({a0, a1, a1, {2, 0, 0}}, {a0, a1, a1, {2, 0, 0}}).hit);  // end to end, still
  CHECK_FALSE(edge_edge_ccd({a0, a1, {0, 1, 0}, {1, 1, 0}}, {a0, a1, {0, 1, 0}, {1, 1, 0}}).hit);
  // degenerate primitives: a zero-length edge, a triangle collapsed to a segment
  CHECK(edge_edge_ccd({a0, a1, {0.5, 1, 0}, {0.5, 1, 0}}, {a0, a1, {0.5, -1, 0}, {0.5, -1, 0}}).hit);
  CHECK(vertex_face_ccd({Vec3(0.5, 1, 0), T0, T1, Vec3(0.5, 0, 0)}, {Vec3(0.5, -1, 0), T0, T1, Vec3(0.5, 0, 0)}).hit);
}

TEST_CASE("ccd: thickness", "[ccd]") {
  CcdResult r = vf({0.2, 0.2, 1}, {0.2, 0.2, 0.1}, 0.2);  // within 0.2 at t = 0.8 / 0.9
  REQUIRE(r.hit);
  CHECK(r.t <= 0.8 / 0.9);
  CHECK(r.t > 0.8 / 0.9 - 1e-3);
  CHECK_FALSE(vf({0.2, 0.2, 1}, {0.2, 0.2, 0.1}, 0.05).hit);
  CHECK(vf({1.1, 0.2, 0}, {1.1, 0.2, 0}, 0.2).hit);  // beside the triangle, within d of its edge
  CHECK_FALSE(vf({1.3, 0.2, 0}, {1.3, 0.2, 0}, 0.2).hit);
  Vec3 a0(0, 0, 0), a1(1, 0, 0);
  CHECK(edge_edge_ccd({a0, a1, {0.5, -1, 1}, {0.5, 1, 1}}, {a0, a1, {0.5, -1, 0.05}, {0.5, 1, 0.05}}, {0.1}).hit);
  CHECK_FALSE(edge_edge_ccd({a0, a1, {0.5, -1, 1}, {0.5, 1, 1}}, {a0, a1, {0.5, -1, 0.15}, {0.5, 1, 0.15}}, {0.1}).hit);
}

TEST_CASE("ccd: random contacts are found no later than they happen", "[ccd]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1, 1), W(0, 1);
  auto rv = [&] { return Vec3(U(rng), U(rng), U(rng)); };
  for (int i = 0; i < 2000; ++i) {
    bool ee = i % 2;
    double tc = (i % 7 == 0) ? 0 : (i % 7 == 1) ? 1 : W(rng);
    Quad at, v, x0, x1;
    for (auto& x : at) x = rv();
    double a = W(rng), b = W(rng);
    if (ee) {  // B put so that B(b) = A(a) at tc
      Vec3 pa = at[0] + a * (at[1] - at[0]), dir = at[3] - at[2];
      at[2] = pa - b * dir;
      at[3] = pa + (1 - b) * dir;
    } else {
      if (a + b > 1) a = 1 - a, b = 1 - b;
      at[0] = (1 - a - b) * at[1] + a * at[2] + b * at[3];
    }
    for (int j = 0; j < 4; ++j) {
      v[j] = (i % 5 == 0) ? Vec3(0, 0, 0) : rv();
      x0[j] = at[j] - tc * v[j];
      x1[j] = at[j] + (1 - tc) * v[j];
    }
    CcdResult r = ee ? edge_edge_ccd(x0, x1) : vertex_face_ccd(x0, x1);
    INFO("query " << i << " tc " << tc);
    REQUIRE(r.hit);
    CHECK(r.t <= tc + 1e-9);
  }
}

namespace {

std::filesystem::path shared_data() {
  if (const char* e = std::getenv("TAUT_TEST_DATA")) return e;
  return std::filesystem::path(TAUT_SOURCE_DIR) / ".." / "shared" / "data";
}

}  // namespace

TEST_CASE("ccd: no false negative on the shared labelled queries", "[ccd][data]") {
  namespace fs = std::filesystem;
  fs::path dir = shared_data() / "ccd-queries";
  if (!fs::is_directory(dir)) {
    WARN("skipped: no CCD queries at " << dir.string() << " (set TAUT_TEST_DATA to the folder holding ccd-queries/)");
    return;
  }
  long n = 0, positives = 0, fn = 0, fp = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ".csv") continue;
    std::string kind = e.path().parent_path().filename().string();
    if (kind != "vertex-face" && kind != "edge-edge") continue;
    std::ifstream in(e.path());
    std::string line;
    std::vector<Vec3> rows;
    std::vector<int> labels;
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::string f[7];
      for (auto& s : f) std::getline(ss, s, ',');
      Vec3 x;
      for (int k = 0; k < 3; ++k)
        x[k] = std::strtod(f[2 * k].c_str(), nullptr) / std::strtod(f[2 * k + 1].c_str(), nullptr);
      rows.push_back(x);
      labels.push_back(std::atoi(f[6].c_str()));
    }
    REQUIRE(rows.size() % 8 == 0);
    for (size_t q = 0; q + 8 <= rows.size(); q += 8) {
      Quad x0{rows[q], rows[q + 1], rows[q + 2], rows[q + 3]}, x1{rows[q + 4], rows[q + 5], rows[q + 6], rows[q + 7]};
      bool hit = kind == "vertex-face" ? vertex_face_ccd(x0, x1).hit : edge_edge_ccd(x0, x1).hit;
      ++n;
      positives += labels[q];
      if (labels[q] && !hit) {
        ++fn;
        UNSCOPED_INFO("false negative: " << e.path().string() << " query " << q / 8);
      }
      fp += !labels[q] && hit;
    }
  }
  INFO(n << " queries, " << positives << " positives, " << fp << " false positives");
  CHECK(n > 0);
  CHECK(fn == 0);
  CHECK(double(fp) <= 0.01 * double(n - positives));
}

namespace {

struct RandomMesh {
  Points x0, x1;
  Tris tris;
  Edges edges;
  SweptMesh swept() const { return {x0, x1, tris, edges}; }
};
RandomMesh random_mesh(std::mt19937& rng, int nv, int nf, double offset) {
  std::uniform_real_distribution<double> U(0, 1), D(-0.05, 0.05);
  std::uniform_int_distribution<int> I(0, nv - 1);
  RandomMesh m;
  m.x0.resize(nv, 3);
  m.x1.resize(nv, 3);
  for (int i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) {
      m.x0(i, k) = U(rng) + offset;
      m.x1(i, k) = m.x0(i, k) + D(rng);
    }
  m.tris.resize(nf, 3);
  for (int f = 0; f < nf; ++f) {
    int a = I(rng), b, c;
    do b = I(rng);
    while (b == a);
    do c = I(rng);
    while (c == a || c == b);
    m.tris.row(f) << a, b, c;
  }
  m.edges = unique_edges(m.tris);
  return m;
}

}  // namespace

TEST_CASE("bvh: unique edges", "[bvh]") {
  Tris t(2, 3);
  t << 0, 1, 2, 2, 1, 3;
  Edges e = unique_edges(t);
  CHECK(e == Edges{{0, 1}, {0, 2}, {1, 2}, {1, 3}, {2, 3}});
}

TEST_CASE("bvh: the same candidates as brute force", "[bvh]") {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 6; ++trial) {
    double d = trial % 2 ? 0.01 : 0;
    // a triangle soup in the unit cube
    RandomMesh m = random_mesh(rng, 300, 400, 0);
    Points c0 = m.x0;
    for (int i = 0; i < m.x0.rows(); ++i) {  // pull every vertex towards a few cluster centres
      int k = i % 37;
      m.x0.row(i) = 0.8 * c0.row(k) + 0.2 * c0.row(i);
      m.x1.row(i) = m.x0.row(i) + (m.x1.row(i) - c0.row(i));
    }
    Candidates bvh = self_candidates(m.swept(), d), brute = self_candidates_brute(m.swept(), d);
    INFO("trial " << trial << ": " << brute.vf.size() << " vf, " << brute.ee.size() << " ee");
    CHECK(!brute.vf.empty());
    CHECK(!brute.ee.empty());
    CHECK(bvh.vf == brute.vf);
    CHECK(bvh.ee == brute.ee);
    CHECK(bvh.fv.empty());
    for (const auto& p : bvh.vf)
      for (int k = 0; k < 3; ++k) CHECK(m.tris(p.face, k) != p.vertex);
    for (const auto& p : bvh.ee) {
      CHECK(p.a < p.b);
      for (int i : m.edges[p.a]) CHECK((i != m.edges[p.b][0] && i != m.edges[p.b][1]));
    }

    RandomMesh o = random_mesh(rng, 100, 150, 0.5);
    Candidates ob = obstacle_candidates(m.swept(), o.swept(), d),
               obr = obstacle_candidates_brute(m.swept(), o.swept(), d);
    CHECK(!obr.vf.empty());
    CHECK(!obr.fv.empty());
    CHECK(!obr.ee.empty());
    CHECK(ob.vf == obr.vf);
    CHECK(ob.fv == obr.fv);
    CHECK(ob.ee == obr.ee);

    // The search goes through pairs of faces whose vertices and edges it owns; vertices in no
    // face (a few in this soup) are queried one by one, and edges in no face (appended here, with
    // the list out of order) through a tree of edges. The same sets either way, and with the
    // topology computed once beforehand.
    std::shuffle(m.edges.begin(), m.edges.end(), rng);
    for (int k = 0; k < 40; ++k) m.edges.push_back({k, k + 150});
    const MeshTopology top = mesh_topology(int(m.x0.rows()), m.tris, m.edges);
    CHECK(top.orphan_vertices);
    CHECK(top.orphan_edges);
    SweptMesh with_top = m.swept();
    with_top.topology = &top;
    const Candidates loose = self_candidates(with_top, d), loose_brute = self_candidates_brute(m.swept(), d);
    CHECK(loose.vf == loose_brute.vf);
    CHECK(loose.ee == loose_brute.ee);
    const Candidates lo = obstacle_candidates(m.swept(), o.swept(), d),
                     lo_brute = obstacle_candidates_brute(m.swept(), o.swept(), d);
    CHECK(lo.vf == lo_brute.vf);
    CHECK(lo.fv == lo_brute.fv);
    CHECK(lo.ee == lo_brute.ee);
  }
}

TEST_CASE("distances: point-triangle and segment-segment against dense sampling", "[ccd]") {
  // The sampled minimum is never below the exact distance (beyond rounding, 1e-12), and exceeds it
  // by at most the sampling step times the largest extent: the nearest sample is that close to the
  // true nearest point.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  auto rnd = [&] { return Vec3(u(rng), u(rng), u(rng)); };
  const int N = 150;
  for (int c = 0; c < 300; ++c) {
    Vec3 p = rnd(), a = rnd(), b = rnd(), d = rnd();
    if (c % 10 == 1) d = a + 0.3 * (b - a);  // a flat triangle; for the segments, a meeting point
    if (c % 10 == 2) b = a;                  // a repeated corner; a zero-length segment
    if (c % 10 == 3) d = p + (b - a);        // parallel segments
    const double ext = std::max({(b - a).norm(), (d - a).norm(), (d - b).norm(), (d - p).norm()});
    const double tri = point_triangle_distance(p, a, b, d);
    double best = INFINITY;
    for (int i = 0; i <= N; ++i)
      for (int j = 0; i + j <= N; ++j) {
        const double s = double(i) / N, t = double(j) / N;
        best = std::min(best, (p - (a + s * (b - a) + t * (d - a))).norm());
      }
    INFO("case " << c);
    CHECK(best >= tri - 1e-12);
    CHECK(best <= tri + 2.0 * ext / N);
    const double seg = segment_segment_distance(a, b, p, d);
    best = INFINITY;
    for (int i = 0; i <= N; ++i)
      for (int j = 0; j <= N; ++j) {
        const double s = double(i) / N, t = double(j) / N;
        best = std::min(best, (a + s * (b - a) - (p + t * (d - p))).norm());
      }
    CHECK(best >= seg - 1e-12);
    CHECK(best <= seg + 2.0 * ext / N);
    // the closest forms' weights name points that are that far apart
    const Closest ct = point_triangle_closest(p, a, b, d), cs = segment_segment_closest(a, b, p, d);
    CHECK(ct.distance == Approx(tri).margin(1e-14));
    CHECK((p - (ct.w[0] * a + ct.w[1] * b + ct.w[2] * d)).norm() == Approx(tri).margin(1e-12));
    CHECK(ct.w[0] + ct.w[1] + ct.w[2] == Approx(1).margin(1e-12));
    CHECK(std::min({ct.w[0], ct.w[1], ct.w[2]}) >= -1e-12);
    CHECK((cs.w[0] * a + cs.w[1] * b - cs.w[2] * p - cs.w[3] * d).norm() == Approx(seg).margin(1e-12));
  }
  // touching: zero
  CHECK(point_triangle_distance(Vec3(0.2, 0.2, 0), T0, T1, T2) == Approx(0).margin(1e-15));
  CHECK(segment_segment_distance(Vec3(0, 0, 0), Vec3(1, 1, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)) ==
        Approx(0).margin(1e-15));
}
