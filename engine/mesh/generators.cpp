#include "engine/mesh/generators.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <stdexcept>

namespace taut {

namespace {

Vec3 plane_point(Plane p, double a, double b) {
  switch (p) {
    case Plane::XY:
      return {a, b, 0.0};
    case Plane::XZ:
      return {a, 0.0, b};
    case Plane::YZ:
      return {0.0, a, b};
  }
  return {a, b, 0.0};
}

}  // namespace

TriMesh make_capsule(double radius, double length, int slices, int stacks) {
  // rings from the top pole to the bottom pole; the equator ring is doubled (one per cap) and the
  // two copies are pulled apart by `length`
  stacks += stacks % 2;
  TriMesh m;
  std::vector<Vec3> pts;
  std::vector<std::array<int, 3>> tris;
  pts.push_back({0, radius + length / 2, 0});
  std::vector<std::vector<int>> rings;
  for (int i = 1; i < stacks + (length > 0 ? 1 : 0); ++i) {
    const int k = length > 0 && i > stacks / 2 ? i - 1 : i;
    const double phi = M_PI * k / stacks;
    const double y = radius * std::cos(phi) + (i <= stacks / 2 ? length / 2 : -length / 2);
    std::vector<int> ring;
    for (int j = 0; j < slices; ++j) {
      const double th = 2 * M_PI * j / slices;
      ring.push_back(int(pts.size()));
      pts.push_back({radius * std::sin(phi) * std::cos(th), y, -radius * std::sin(phi) * std::sin(th)});
    }
    rings.push_back(ring);
  }
  const int bottom = int(pts.size());
  pts.push_back({0, -radius - length / 2, 0});
  for (int j = 0; j < slices; ++j) {
    const int j1 = (j + 1) % slices;
    tris.push_back({0, rings.front()[j], rings.front()[j1]});
    tris.push_back({bottom, rings.back()[j1], rings.back()[j]});
  }
  for (size_t r = 0; r + 1 < rings.size(); ++r)
    for (int j = 0; j < slices; ++j) {
      const int j1 = (j + 1) % slices;
      const int a = rings[r][j], b = rings[r][j1], c = rings[r + 1][j], d = rings[r + 1][j1];
      tris.push_back({a, c, d});
      tris.push_back({a, d, b});
    }
  m.x.resize(pts.size(), 3);
  for (size_t i = 0; i < pts.size(); ++i) m.x.row(i) = pts[i].transpose();
  m.f.resize(tris.size(), 3);
  for (size_t i = 0; i < tris.size(); ++i) m.f.row(i) << tris[i][0], tris[i][1], tris[i][2];
  return m;
}

TriMesh make_sphere(double radius, int slices, int stacks) { return make_capsule(radius, 0.0, slices, stacks); }

TriMesh make_box_surface(const Vec3& size) {
  TriMesh m;
  m.x.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.x.row(i) << (i & 1 ? 0.5 : -0.5) * size.x(), (i & 2 ? 0.5 : -0.5) * size.y(), (i & 4 ? 0.5 : -0.5) * size.z();
  // faces as quads (corner bits), counter-clockwise from outside
  const int quads[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  m.f.resize(12, 3);
  for (int q = 0; q < 6; ++q) {
    m.f.row(2 * q) << quads[q][0], quads[q][1], quads[q][2];
    m.f.row(2 * q + 1) << quads[q][0], quads[q][2], quads[q][3];
  }
  return m;
}

TriMesh make_plane_square(const Vec3& center, double half) {
  TriMesh m;
  m.x.resize(4, 3);
  m.x << -half, 0, -half, half, 0, -half, half, 0, half, -half, 0, half;
  m.x.rowwise() += Vec3(center.x(), 0, center.z()).transpose();
  m.f.resize(2, 3);
  m.f << 0, 2, 1, 0, 3, 2;  // counter-clockwise seen from +y
  return m;
}

int grid_vertex_count(const GridDef& d) { return (d.resolution[0] + 1) * (d.resolution[1] + 1); }

int box_vertex_count(const BoxDef& d) { return (d.resolution[0] + 1) * (d.resolution[1] + 1) * (d.resolution[2] + 1); }

TriMesh make_grid(const GridDef& d) {
  const int nx = d.resolution[0], ny = d.resolution[1];
  if (nx < 1 || ny < 1 || !(d.size[0] > 0) || !(d.size[1] > 0))
    throw std::invalid_argument("grid needs resolution >= 1 and size > 0");
  TriMesh m;
  m.x.resize(grid_vertex_count(d), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double a = (double(i) / nx - 0.5) * d.size[0];
      const double b = (double(j) / ny - 0.5) * d.size[1];
      m.x.row(j * (nx + 1) + i) = (d.center + plane_point(d.plane, a, b)).transpose();
    }
  m.f.resize(2 * nx * ny, 3);
  int t = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int v00 = j * (nx + 1) + i, v10 = v00 + 1, v01 = v00 + nx + 1, v11 = v01 + 1;
      if ((i + j) % 2 == 0) {
        m.f.row(t++) << v00, v10, v11;
        m.f.row(t++) << v00, v11, v01;
      } else {
        m.f.row(t++) << v00, v10, v01;
        m.f.row(t++) << v10, v11, v01;
      }
    }
  return m;
}

TetMesh make_box(const BoxDef& d) {
  const int nx = d.resolution[0], ny = d.resolution[1], nz = d.resolution[2];
  if (nx < 1 || ny < 1 || nz < 1 || !(d.size.minCoeff() > 0))
    throw std::invalid_argument("box needs resolution >= 1 and size > 0");
  TetMesh m;
  m.x.resize(box_vertex_count(d), 3);
  auto id = [&](int i, int j, int k) { return (k * (ny + 1) + j) * (nx + 1) + i; };
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        const Vec3 r(double(i) / nx - 0.5, double(j) / ny - 0.5, double(k) / nz - 0.5);
        m.x.row(id(i, j, k)) = (d.center + r.cwiseProduct(d.size)).transpose();
      }
  // Kuhn subdivision: one tetrahedron per permutation of the axes, walking 000 -> 111.
  // Neighbouring cubes then agree on the diagonals of shared faces.
  static const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  m.t.resize(6 * nx * ny * nz, 4);
  int t = 0;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        for (const auto& p : perms) {
          int c[3] = {0, 0, 0};
          int v[4];
          v[0] = id(i, j, k);
          for (int s = 0; s < 3; ++s) {
            c[p[s]] = 1;
            v[s + 1] = id(i + c[0], j + c[1], k + c[2]);
          }
          const Vec3 a = m.x.row(v[0]), b = m.x.row(v[1]), cc = m.x.row(v[2]), dd = m.x.row(v[3]);
          if ((b - a).dot((cc - a).cross(dd - a)) < 0) std::swap(v[2], v[3]);
          m.t.row(t++) << v[0], v[1], v[2], v[3];
        }
  return m;
}

Tris boundary_faces(const Tets& tets, std::vector<int>* owner) {
  // faces opposite each vertex, ordered so the normal points away from that vertex
  static const int face[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  std::map<std::array<int, 3>, std::pair<int, std::array<int, 4>>> seen;  // key -> count, (tet, a, b, c)
  for (int e = 0; e < tets.rows(); ++e)
    for (const auto& f : face) {
      std::array<int, 3> key{tets(e, f[0]), tets(e, f[1]), tets(e, f[2])};
      std::array<int, 3> sorted = key;
      std::sort(sorted.begin(), sorted.end());
      auto [it, inserted] = seen.try_emplace(sorted, 0, std::array<int, 4>{e, key[0], key[1], key[2]});
      it->second.first++;
    }
  std::vector<std::array<int, 4>> out;
  for (const auto& [k, v] : seen)
    if (v.first == 1) out.push_back(v.second);
  std::sort(out.begin(), out.end());
  Tris f(out.size(), 3);
  if (owner) owner->resize(out.size());
  for (size_t i = 0; i < out.size(); ++i) {
    f.row(i) << out[i][1], out[i][2], out[i][3];
    if (owner) (*owner)[i] = out[i][0];
  }
  return f;
}

}  // namespace taut
