#include <catch2/catch.hpp>
#include <map>

#include "engine/dynamics/energies.hpp"
#include "engine/mesh/generators.hpp"

using namespace taut;

TEST_CASE("grid: counts, index layout, consistent orientation", "[mesh]") {
  GridDef d;
  d.size = {2.0, 1.0};
  d.resolution = {4, 3};
  d.center = {0, 1, 0};
  d.plane = Plane::XZ;
  const TriMesh m = make_grid(d);
  CHECK(m.x.rows() == 5 * 4);
  CHECK(m.f.rows() == 2 * 4 * 3);
  CHECK(grid_vertex_count(d) == 20);
  // vertex (i, j) at index j * 5 + i, from the minimum corner
  CHECK(m.x.row(0).transpose().isApprox(Vec3(-1, 1, -0.5)));
  CHECK(m.x.row(4).transpose().isApprox(Vec3(1, 1, -0.5)));
  CHECK(m.x.row(19).transpose().isApprox(Vec3(1, 1, 0.5)));
  // all normals on one side, total area = width * height
  double area = 0;
  Vec3 n0 = Vec3::Zero();
  for (int t = 0; t < m.f.rows(); ++t) {
    const Vec3 a = m.x.row(m.f(t, 0)), b = m.x.row(m.f(t, 1)), c = m.x.row(m.f(t, 2));
    const Vec3 n = (b - a).cross(c - a);
    if (t == 0) n0 = n;
    CHECK(n.dot(n0) > 0);
    area += 0.5 * n.norm();
  }
  CHECK(area == Approx(2.0));
}

TEST_CASE("box: positive tetrahedra filling the volume, closed outward boundary", "[mesh]") {
  BoxDef d;
  d.size = {1.0, 0.5, 0.25};
  d.resolution = {4, 2, 3};
  const TetMesh m = make_box(d);
  CHECK(m.x.rows() == 5 * 3 * 4);
  CHECK(m.t.rows() == 6 * 4 * 2 * 3);
  double volume = 0;
  for (int t = 0; t < m.t.rows(); ++t) {
    const TetRest r = tet_rest(m.x.row(m.t(t, 0)), m.x.row(m.t(t, 1)), m.x.row(m.t(t, 2)), m.x.row(m.t(t, 3)));
    CHECK(r.volume > 0);
    volume += r.volume;
  }
  CHECK(volume == Approx(1.0 * 0.5 * 0.25));

  std::vector<int> owner;
  const Tris f = boundary_faces(m.t, &owner);
  // each cube face on the boundary is two triangles
  CHECK(f.rows() == 2 * 2 * (4 * 2 + 2 * 3 + 4 * 3));
  CHECK(owner.size() == size_t(f.rows()));
  // closed: every edge in exactly two faces, once in each direction
  std::map<std::pair<int, int>, int> directed;
  double enclosed = 0;  // divergence theorem: outward faces enclose +volume
  for (int t = 0; t < f.rows(); ++t) {
    for (int k = 0; k < 3; ++k) directed[{f(t, k), f(t, (k + 1) % 3)}]++;
    const Vec3 a = m.x.row(f(t, 0)), b = m.x.row(f(t, 1)), c = m.x.row(f(t, 2));
    enclosed += a.dot(b.cross(c)) / 6.0;
  }
  for (const auto& [e, n] : directed) {
    CHECK(n == 1);
    CHECK(directed.count({e.second, e.first}) == 1);
  }
  CHECK(enclosed == Approx(volume));
}

TEST_CASE("generators reject empty resolutions and sizes", "[mesh]") {
  GridDef g;
  g.resolution = {0, 3};
  CHECK_THROWS_AS(make_grid(g), std::invalid_argument);
  BoxDef b;
  b.size = {1, 0, 1};
  CHECK_THROWS_AS(make_box(b), std::invalid_argument);
}
