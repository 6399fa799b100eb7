#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "engine/mesh/export.hpp"
#include "engine/mesh/import.hpp"
#include "engine/step/model.hpp"

using namespace taut;
namespace fs = std::filesystem;

namespace {

// A fresh directory per test case, removed afterwards.
struct TempDir {
  fs::path dir;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "taut-import-XXXXXX").string();
    dir = mkdtemp(tmpl.data());
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    const fs::path p = dir / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
  }
};

// message of the MeshImportError that importing `path` throws
std::string import_error(const std::string& path) {
  try {
    import_mesh(path);
  } catch (const MeshImportError& e) {
    return e.what();
  }
  return "(no error)";
}

const char* quad_obj =
    "# a unit square of two triangles\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    "f 1 2 3\nf 1 3 4\n";

double total_area(const TriMesh& m) {
  double a = 0;
  for (int t = 0; t < m.f.rows(); ++t) {
    const Vec3 p = m.x.row(m.f(t, 0)), q = m.x.row(m.f(t, 1)), r = m.x.row(m.f(t, 2));
    a += 0.5 * (q - p).cross(r - p).norm();
  }
  return a;
}

}  // namespace

TEST_CASE("import: OBJ quad of two triangles", "[import]") {
  TempDir tmp;
  const TriMesh m = import_mesh(tmp.write("quad.obj", quad_obj));
  CHECK(m.x.rows() == 4);
  CHECK(m.f.rows() == 2);
  CHECK(total_area(m) == Approx(1.0));
  // vertices in the order the faces first use them: here the file's order
  CHECK(m.x.row(0).transpose().isApprox(Vec3(0, 0, 0)));
  CHECK(m.x.row(2).transpose().isApprox(Vec3(1, 1, 0)));
  CHECK(m.f(1, 2) == 3);
}

TEST_CASE("import: PLY, ASCII STL (vertices joined) and glTF", "[import]") {
  TempDir tmp;
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n2 0 0\n2 0 2\n0 0 2\n3 0 2 1\n3 0 3 2\n";
  const TriMesh p = import_mesh(tmp.write("quad.ply", ply));
  CHECK(p.x.rows() == 4);
  CHECK(p.f.rows() == 2);
  CHECK(total_area(p) == Approx(4.0));

  const std::string stl =
      "solid quad\n"
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\nendfacet\n"
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\n"
      "endsolid quad\n";
  const TriMesh s = import_mesh(tmp.write("quad.stl", stl));
  CHECK(s.x.rows() == 4);  // six stored corners, four distinct positions
  CHECK(s.f.rows() == 2);
  CHECK(total_area(s) == Approx(1.0));

  // glTF 2.0 with the buffer inline: positions (4 x vec3 float) and indices (6 x ushort)
  // bytes: 48 of positions {0,0,0, 1,0,0, 1,1,0, 0,1,0}, then indices {0,1,2, 0,2,3}
  const std::string b64 = "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAACAPwAAgD8AAAAAAAAAAAAAgD8AAAAAAAABAAIAAAACAAMA";
  const std::string gltf = R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
    "nodes":[{"mesh":0,"translation":[0,0,5]}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],
    "buffers":[{"byteLength":60,"uri":"data:application/octet-stream;base64,)" +
                           b64 + R"("}],
    "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":12}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
                 {"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}]})";
  const TriMesh g = import_mesh(tmp.write("quad.gltf", gltf));
  CHECK(g.x.rows() == 4);
  CHECK(g.f.rows() == 2);
  CHECK(total_area(g) == Approx(1.0));
  CHECK(g.x.col(2).minCoeff() == Approx(5.0));  // the node's translation is applied
}

TEST_CASE("import: several objects in one file are merged", "[import]") {
  TempDir tmp;
  const std::string two =
      "o a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"
      "o b\nv 0 1 0\nf 1 3 4\n";
  const TriMesh m = import_mesh(tmp.write("two.obj", two));
  CHECK(m.x.rows() == 4);  // the shared edge joins the two objects
  CHECK(m.f.rows() == 2);
}

TEST_CASE("import: errors name the file and the problem", "[import]") {
  TempDir tmp;
  auto has = [](const std::string& msg, const std::string& part) {
    INFO(msg);
    CHECK(msg.find(part) != std::string::npos);
  };
  const std::string missing = (tmp.dir / "missing.obj").string();
  has(import_error(missing), missing + ": no such file");

  const std::string junk = tmp.write("junk.xyz123", "this is not a mesh\n");
  has(import_error(junk), junk + ": cannot read mesh");

  const std::string empty = tmp.write("empty.obj", "# nothing\nv 0 0 0\n");
  has(import_error(empty), empty + ": the mesh has no faces");

  const std::string line = tmp.write("line.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n");
  has(import_error(line), line + ": face 0 is a line; a cloth mesh holds triangles only");

  const std::string quad = tmp.write("poly.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
  has(import_error(quad), quad + ": face 0 has 4 vertices; only triangle meshes are supported");

  // three triangles on edge 1-2
  const std::string fin =
      tmp.write("fin.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 1 0 1\nf 1 2 3\nf 2 4 3\nf 2 3 5\n");
  has(import_error(fin), fin + ": non-manifold: edge");

  // two triangles touching at one vertex only (a bow tie)
  const std::string bow = tmp.write("bow.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 2 1 0\nv 2 2 0\nf 1 2 3\nf 3 4 5\n");
  has(import_error(bow), bow + ": non-manifold: vertex 2 joins separate fans");

  // the second triangle flipped: both traverse 1 -> 3
  const std::string flip2 = tmp.write("flip2.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 4 3 1\n");
  has(import_error(flip2),
      flip2 + ": inconsistently oriented: triangles 0 and 1 traverse edge (2, 0) in the same direction");

  const std::string flat = tmp.write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 4 2\n");
  has(import_error(flat), flat + ": degenerate triangle 0 (zero area)");
}

TEST_CASE("check_cloth_mesh: repeated vertex and repeated triangle", "[import]") {
  TriMesh m;
  m.x.resize(3, 3);
  m.x << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.f.resize(1, 3);
  m.f << 0, 1, 1;
  CHECK_THROWS_WITH(check_cloth_mesh(m, "t"), Catch::Contains("degenerate triangle 0 (a repeated vertex)"));
  m.f.resize(2, 3);
  m.f << 0, 1, 2, 1, 2, 0;
  CHECK_THROWS_WITH(check_cloth_mesh(m, "t"), Catch::Contains("repeats an earlier one"));
  m.f.resize(0, 3);
  CHECK_THROWS_WITH(check_cloth_mesh(m, "t"), "t: the mesh has no faces");
}

TEST_CASE("export: OBJ and PLY round-trip through the importer", "[import]") {
  TempDir tmp;
  GridDef g;
  g.resolution = {3, 2};
  const TriMesh grid = make_grid(g);
  ExportMesh a{"sheet", grid.x, grid.f};
  ExportMesh b{"moved", grid.x, grid.f};
  b.x.col(2).array() += 1.0;
  for (const auto& [ext, format] : {std::pair{"obj", MeshFormat::Obj}, std::pair{"ply", MeshFormat::Ply}}) {
    const std::string path = (tmp.dir / (std::string("out.") + ext)).string();
    write_meshes(path, {a, b}, format);
    CHECK(!fs::exists(path + ".part"));
    const TriMesh m = import_mesh(path);
    CHECK(m.x.rows() == 2 * grid.x.rows());
    CHECK(m.f.rows() == 2 * grid.f.rows());
    CHECK(total_area(m) == Approx(2.0));
  }
  std::ifstream in(tmp.dir / "out.obj");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(text.find("o sheet\n") != std::string::npos);
  CHECK(text.find("o moved\n") != std::string::npos);
  CHECK_THROWS_WITH(write_meshes((tmp.dir / "no" / "dir.obj").string(), {a}, MeshFormat::Obj),
                    Catch::Contains("dir.obj: cannot write: No such file or directory"));
}

TEST_CASE("build_model: a file mesh is cloth, scaled and translated", "[import]") {
  TempDir tmp;
  SimDef def;
  def.materials.emplace_back().name = std::string(1, 'c');  // (= "c" trips GCC 12's false -Wrestrict)
  MeshDef m;
  m.name = "sheet";
  m.source = MeshSource::File;
  m.file.path = tmp.write("quad.obj", quad_obj);
  m.file.scale = 2.0;
  m.file.translate = Vec3(0, 1, 0);
  def.meshes.push_back(m);
  const Model model = build_model(def);  // imports the file itself
  CHECK(model.num_vertices() == 4);
  CHECK(model.tris.size() == 2);
  CHECK(model.X.row(2).transpose().isApprox(Vec3(2, 3, 0)));
  CHECK(model.hinges.size() == 1);
  CHECK(model.mass.sum() == Approx(0.1 * 4.0));

  def.materials[0].kind = MaterialKind::Solid;
  CHECK_THROWS_WITH(build_model(def), Catch::Contains("tetrahedral import is not supported"));
  def.materials[0].kind = MaterialKind::Cloth;
  def.meshes[0].file.path = (tmp.dir / "nope.obj").string();
  CHECK_THROWS_WITH(build_model(def), Catch::Contains("mesh 'sheet': ") && Catch::Contains("no such file"));
}
