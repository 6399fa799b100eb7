#include "engine/mesh/import.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <filesystem>
#include <map>
#include <numeric>
#include <set>

namespace taut {

namespace {

[[noreturn]] void fail(const std::string& what, const std::string& message) {
  throw MeshImportError(what + ": " + message);
}

// built by appending: "(" + std::to_string(a) trips GCC 12's false -Wrestrict warning
std::string edge_name(int a, int b) {
  std::string s(1, '(');
  s += std::to_string(a);
  s += ", ";
  s += std::to_string(b);
  s += ')';
  return s;
}

int find(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

void check_cloth_mesh(const TriMesh& m, const std::string& what) {
  const int nt = int(m.f.rows()), nv = int(m.x.rows());
  if (nt == 0) fail(what, "the mesh has no faces");
  for (int t = 0; t < nt; ++t) {
    const int a = m.f(t, 0), b = m.f(t, 1), c = m.f(t, 2);
    if (a == b || b == c || a == c) fail(what, "degenerate triangle " + std::to_string(t) + " (a repeated vertex)");
    const Vec3 p = m.x.row(a), q = m.x.row(b), r = m.x.row(c);
    // relative to the longest edge, so that the test does not depend on the file's units
    const double longest = std::max({(q - p).squaredNorm(), (r - q).squaredNorm(), (p - r).squaredNorm()});
    if (!((q - p).cross(r - p).norm() > 1e-12 * longest))
      fail(what, "degenerate triangle " + std::to_string(t) + " (zero area)");
  }
  // directed edges: each (a, b) may occur once; undirected ones at most twice
  std::map<std::pair<int, int>, std::vector<int>> edges;  // (min, max) -> triangles
  std::map<std::pair<int, int>, int> directed;
  std::set<std::array<int, 3>> seen;
  for (int t = 0; t < nt; ++t) {
    std::array<int, 3> key{m.f(t, 0), m.f(t, 1), m.f(t, 2)};
    std::sort(key.begin(), key.end());
    if (!seen.insert(key).second) fail(what, "non-manifold: triangle " + std::to_string(t) + " repeats an earlier one");
    for (int k = 0; k < 3; ++k) {
      const int a = m.f(t, k), b = m.f(t, (k + 1) % 3);
      auto& list = edges[{std::min(a, b), std::max(a, b)}];
      list.push_back(t);
      if (list.size() > 2)
        fail(what, "non-manifold: edge " + edge_name(a, b) + " is shared by more than two triangles (" +
                       std::to_string(list[0]) + ", " + std::to_string(list[1]) + ", " + std::to_string(t) + ")");
      auto [it, fresh] = directed.try_emplace({a, b}, t);
      if (!fresh)
        fail(what, "inconsistently oriented: triangles " + std::to_string(it->second) + " and " + std::to_string(t) +
                       " traverse edge " + edge_name(a, b) + " in the same direction");
    }
  }
  // each vertex's triangles must be one fan: connected through edges at that vertex
  std::vector<std::vector<int>> around(nv);
  for (int t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) around[m.f(t, k)].push_back(t);
  for (int v = 0; v < nv; ++v) {
    const auto& ts = around[v];
    if (ts.size() < 2) continue;
    std::vector<int> parent(ts.size());
    std::iota(parent.begin(), parent.end(), 0);
    std::map<int, int> by_neighbour;  // other end of an edge at v -> first triangle (local index) using it
    for (int i = 0; i < int(ts.size()); ++i)
      for (int k = 0; k < 3; ++k) {
        const int w = m.f(ts[i], k);
        if (w == v) continue;
        auto [it, fresh] = by_neighbour.try_emplace(w, i);
        if (!fresh) parent[find(parent, i)] = find(parent, it->second);
      }
    for (int i = 1; i < int(ts.size()); ++i)
      if (find(parent, i) != find(parent, 0))
        fail(what, "non-manifold: vertex " + std::to_string(v) + " joins separate fans of triangles (" +
                       std::to_string(ts[0]) + " and " + std::to_string(ts[i]) + " touch only there)");
  }
}

TriMesh import_mesh(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail(path, "no such file");
  if (std::filesystem::is_directory(path, ec)) fail(path, "is a directory, expected a mesh file");
  Assimp::Importer importer;
  // no aiProcess_Triangulate: a polygon is reported, not silently split (its split is ambiguous)
  const aiScene* scene = importer.ReadFile(path, 0);
  auto unreadable = [&] {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "unknown error";
    fail(path, "cannot read mesh (OBJ, PLY, STL or glTF): " + why);
  };
  if (!scene) unreadable();
  unsigned faces = 0;
  for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) faces += scene->mMeshes[mi]->mNumFaces;
  // before post-processing, which fails on an empty scene with a less helpful message
  if (faces == 0) fail(path, "the mesh has no faces");
  // node transforms (glTF) baked into the vertices
  scene = importer.ApplyPostProcessing(aiProcess_PreTransformVertices);
  if (!scene || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) unreadable();
  TriMesh out;
  std::map<std::array<double, 3>, int> index;  // position -> vertex
  std::vector<std::array<double, 3>> xs;
  std::vector<std::array<int, 3>> fs;
  for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
    const aiMesh* mesh = scene->mMeshes[mi];
    for (unsigned fi = 0; fi < mesh->mNumFaces; ++fi) {
      const aiFace& face = mesh->mFaces[fi];
      if (face.mNumIndices < 3)
        fail(path, "face " + std::to_string(fs.size()) + " is a " + (face.mNumIndices == 2 ? "line" : "point") +
                       "; a cloth mesh holds triangles only");
      if (face.mNumIndices > 3)
        fail(path, "face " + std::to_string(fs.size()) + " has " + std::to_string(face.mNumIndices) +
                       " vertices; only triangle meshes are supported (triangulate it first)");
      std::array<int, 3> tri;
      for (int k = 0; k < 3; ++k) {
        const aiVector3D& p = mesh->mVertices[face.mIndices[k]];
        const std::array<double, 3> key{double(p.x), double(p.y), double(p.z)};
        auto [it, fresh] = index.try_emplace(key, int(xs.size()));
        if (fresh) xs.push_back(key);
        tri[k] = it->second;
      }
      fs.push_back(tri);
    }
  }
  out.x.resize(Eigen::Index(xs.size()), 3);
  for (size_t i = 0; i < xs.size(); ++i) out.x.row(Eigen::Index(i)) = Vec3(xs[i][0], xs[i][1], xs[i][2]);
  out.f.resize(Eigen::Index(fs.size()), 3);
  for (size_t i = 0; i < fs.size(); ++i) out.f.row(Eigen::Index(i)) << fs[i][0], fs[i][1], fs[i][2];
  if (!out.x.allFinite()) fail(path, "non-finite vertex positions");
  check_cloth_mesh(out, path);
  return out;
}

}  // namespace taut
