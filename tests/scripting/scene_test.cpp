// Loading scenes: the shipped scenes load; bad ones fail with file:line, the key and what was expected.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "engine/step/fabrics.hpp"
#include "scripting/scene.hpp"

using namespace taut;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace {

const std::string kGood = R"(return {
  name = "t",
  dt = 0.01,
  steps = 5,
  materials = {
    cotton = { kind = "cloth", density = 0.2, stretch = 100 },
    rubber = { kind = "solid", young = 1e5, poisson = 0.3 },
  },
  meshes = {
    { name = "sheet", material = "cotton", grid = { size = {1, 2}, resolution = {2, 3} } },
    { name = "bar", material = "rubber", box = { resolution = {2, 1, 1} } },
  },
  pins = {
    { name = "a", mesh = "sheet", vertices = {0, 1} },
    { name = "b", mesh = "bar", where = function(x, y, z) return x < -0.49 end },
  },
  render = { every = 2, camera = { eye = {0, 0, 3} } },
})";

// Replaces the first occurrence of `from` in the good scene.
std::string edit(const std::string& from, const std::string& to) {
  std::string s = kGood;
  const size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

std::string error_of(const std::string& source, const SandboxLimits& limits = {}) {
  try {
    load_scene_source(source, "scene.lua", limits);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("a good scene loads into plain definitions", "[scene]") {
  const LoadedScene s = load_scene_source(kGood, "scene.lua");
  CHECK(s.scene.name == "t");
  CHECK(s.scene.sim.dt == 0.01);
  CHECK(s.scene.sim.steps == 5);
  REQUIRE(s.scene.sim.materials.size() == 2);
  CHECK(s.scene.sim.materials[0].name == "cotton");  // name order
  CHECK(s.scene.sim.materials[0].cloth.density == 0.2);
  CHECK(s.scene.sim.materials[0].cloth.shear == ClothParams{}.shear);  // default kept
  REQUIRE(s.scene.sim.meshes.size() == 2);
  CHECK(s.scene.sim.meshes[0].grid.resolution == std::array<int, 2>{2, 3});
  CHECK(s.scene.sim.meshes[1].material == 1);
  REQUIRE(s.scene.sim.pins.size() == 2);
  CHECK(s.scene.sim.pins[0].vertices == std::vector<int>{0, 1});
  CHECK(s.scene.sim.pins[1].vertices.size() == 4);  // the x = -0.5 face of a 2x1x1 box
  CHECK(s.scene.render.every == 2);
  REQUIRE(s.scene.render.camera.eye);
  CHECK(s.scene.render.camera.eye->z() == 3);
  CHECK_FALSE(s.scene.render.camera.target);
  CHECK_FALSE(s.script->has_on_step());
}

TEST_CASE("the shipped scenes load", "[scene]") {
  for (const char* name : {"hanging_cloth", "drape_bar", "draped_disc"}) {
    INFO(name);
    const LoadedScene s = load_scene(std::string(TAUT_SOURCE_DIR) + "/assets/scenes/" + name + ".lua");
    CHECK(s.scene.name == name);
    CHECK(!s.scene.sim.pins.empty());
  }
}

TEST_CASE("a syntax error names the file and line", "[scene]") {
  const std::string path = std::string(TAUT_SOURCE_DIR) + "/tests/scripting/scenes/syntax_error.lua";
  try {
    load_scene(path);
    FAIL("no error");
  } catch (const SceneError& e) {
    CHECK_THAT(e.what(), StartsWith(path + ":5:"));  // Lua reports the token after the missing comma
  }
}

TEST_CASE("validation errors name file:line, the key and what was expected", "[scene]") {
  CHECK_THAT(error_of(edit("resolution = {2, 3}", "resolution = {0, 3}")),
             StartsWith("scene.lua:10: meshes[1].grid.resolution: expected two integers in [1, 1000]") &&
                 Contains("got a table"));
  CHECK_THAT(error_of(edit("density = 0.2", "density = -1")),
             StartsWith("scene.lua:6: materials.cotton.density: expected a number > 0 (kg/m^2), got -1"));
  CHECK_THAT(error_of(edit("dt = 0.01", "dt = \"fast\"")),
             StartsWith("scene.lua:3: dt: expected a number in (0, 1] (s), got 'fast'"));
  CHECK_THAT(error_of(edit("steps = 5", "stepz = 5")), StartsWith("scene.lua:4: stepz: unknown key (expected one of:"));
  CHECK_THAT(
      error_of(edit("material = \"cotton\"", "material = \"silk\"")),
      StartsWith("scene.lua:10: meshes[1].material: expected the name of a material in 'materials' or of a preset "
                 "(ivory-rib-knit, ") &&
          Contains("royal-target), got 'silk'"));
  CHECK_THAT(
      error_of(edit("vertices = {0, 1}", "vertices = {0, 12}")),
      StartsWith("scene.lua:14: pins[1].vertices[2]: expected a vertex index in [0, 11] of mesh 'sheet', got 12"));
  CHECK_THAT(error_of(edit("kind = \"cloth\"", "kind = \"wool\"")),
             StartsWith("scene.lua:6: materials.cotton.kind: expected \"cloth\" or \"solid\", got 'wool'"));
  CHECK_THAT(error_of(edit("grid = { size", "box = { size")),
             StartsWith("scene.lua:10: meshes[1].box: a box is a solid"));
  CHECK_THAT(error_of(edit("stretch = 100", "young = 100")),
             StartsWith("scene.lua:6: materials.cotton.young: not a cloth parameter"));
  CHECK_THAT(error_of(edit("x < -0.49", "x < -5")), StartsWith("scene.lua:15: pins[2]: selects no vertex"));
  CHECK_THAT(error_of(edit("every = 2", "every = 0")),
             StartsWith("scene.lua:17: render.every: expected an integer >= 1"));
  CHECK_THAT(error_of(edit("stretch = 100", "stretch = 100, strain_limiting = { round_tolerance = 1 }")),
             StartsWith("scene.lua:6: materials.cotton.strain_limiting.round_tolerance: expected a number in [0, 1)"));
  CHECK(load_scene_source(edit("stretch = 100", "stretch = 100, strain_limiting = { round_tolerance = 1e-5 }"),
                          "scene.lua")
            .scene.sim.materials[0]
            .limiting.round_tolerance == 1e-5);
  CHECK_THAT(error_of(edit("stretch = 100", "stretch = 100, strain_limiting = { metric = \"energy\" }")),
             StartsWith("scene.lua:6: materials.cotton.strain_limiting.metric: expected \"incremental\" or "
                        "\"mass\", got 'energy'"));
  {
    const LoadedScene s =
        load_scene_source(edit("stretch = 100", "stretch = 100, strain_limiting = { metric = \"mass\" }"), "scene.lua");
    CHECK_FALSE(s.scene.sim.materials[0].limiting.incremental_metric);
    CHECK(load_scene_source(kGood, "scene.lua").scene.sim.materials[0].limiting.incremental_metric);  // the default
  }
  // a ["quoted"] key is mapped like a plain one
  {
    std::string quoted = edit("cotton = { kind", "[\"cotton\"] = { kind");
    quoted.replace(quoted.find("density = 0.2"), 13, "density = -1");
    CHECK_THAT(error_of(quoted), StartsWith("scene.lua:6: materials.cotton.density"));
  }
  CHECK_THAT(error_of("return 42"),
             StartsWith("scene.lua:1: scene: expected the script to return a scene table, got 42"));
  CHECK_THAT(error_of("error('boom')"), StartsWith("scene.lua:1: boom"));
}

TEST_CASE("on_step moves pins: its errors name the step", "[scene]") {
  const std::string moving = edit("render =", R"(on_step = function(t, step)
    return { a = { translate = {t, 0, 0} } }
  end,
  render =)");
  LoadedScene s = load_scene_source(moving, "scene.lua");
  REQUIRE(s.script->has_on_step());
  const auto motion = s.script->on_step(0.5, 3);
  REQUIRE(motion.pins.size() == 1);
  CHECK(motion.obstacles.empty());
  CHECK(motion.pins[0].first == 0);
  CHECK(motion.pins[0].second.translate.x() == 0.5);

  const std::string bad_source = edit("render =", "on_step = function(t, step) return { c = {} } end,\n  render =");
  LoadedScene bad = load_scene_source(bad_source, "scene.lua");
  // a bad result names the line where on_step is defined
  const auto line = std::count(bad_source.begin(), bad_source.begin() + long(bad_source.find("on_step")), '\n') + 1;
  CHECK_THROWS_WITH(
      bad.script->on_step(0.01, 0),
      StartsWith("scene.lua:" + std::to_string(line) + ": on_step at step 0: c: not a pin or obstacle of this scene"));
  LoadedScene err = load_scene_source(
      edit("render =", "on_step = function(t, step) error('at ' .. step) end,\n  render ="), "scene.lua");
  CHECK_THROWS_WITH(err.script->on_step(0.01, 7), Contains("at 7") && Contains("on_step at step 7"));
}

namespace {

// A scene file and its mesh files in a fresh directory, removed afterwards.
struct SceneDir {
  std::filesystem::path dir;
  SceneDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "taut-scene-XXXXXX").string();
    dir = mkdtemp(tmpl.data());
    std::filesystem::create_directory(dir / "meshes");
    // a unit square of two triangles, and a square with one quad
    std::ofstream(dir / "meshes" / "sheet.obj") << "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 3 2\nf 1 4 3\n";
    std::ofstream(dir / "meshes" / "quad.obj") << "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 4 3 2\n";
  }
  ~SceneDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  std::string path() const { return (dir / "scene.lua").string(); }
};

const std::string kFile = R"(return {
  materials = {
    cotton = { kind = "cloth" },
    rubber = { kind = "solid" },
  },
  meshes = {
    { name = "sheet", material = "cotton", file = "meshes/sheet.obj", scale = 2, translate = {0, 1, 0} },
  },
  pins = {
    { name = "edge", mesh = "sheet", where = function(x, y, z) return z > 1.5 end },
    { name = "corner", mesh = "sheet", vertices = {2} },
  },
  render = false,
})";

std::string file_scene(const std::string& from, const std::string& to) {
  std::string s = kFile;
  const size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

std::string file_error(const SceneDir& d, const std::string& source) {
  try {
    load_scene_source(source, d.path());
  } catch (const SceneError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("a file mesh loads relative to the scene, scaled and translated: pins select on it", "[scene]") {
  SceneDir d;
  const LoadedScene s = load_scene_source(kFile, d.path());
  REQUIRE(s.scene.sim.meshes.size() == 1);
  const MeshDef& m = s.scene.sim.meshes[0];
  CHECK(m.source == MeshSource::File);
  CHECK(mesh_vertex_count(m) == 4);
  // vertices in the order the faces first use them: file vertices 1, 3, 2, 4
  CHECK(m.file.mesh.x.row(1).transpose().isApprox(Vec3(2, 1, 2)));
  CHECK(m.file.mesh.x.row(2).transpose().isApprox(Vec3(2, 1, 0)));
  REQUIRE(s.scene.sim.pins.size() == 2);
  CHECK(s.scene.sim.pins[0].vertices == std::vector<int>{1, 3});  // z = 2 after scaling
  CHECK(s.scene.sim.pins[1].vertices == std::vector<int>{2});
  const Model model = build_model(s.scene.sim);
  CHECK(model.tris.size() == 2);
}

TEST_CASE("file mesh errors name the scene line, the key and the mesh file's problem", "[scene]") {
  SceneDir d;
  const std::string at = d.path() + ":7: meshes[1].";
  const std::string mesh_dir = (d.dir / "meshes").string();
  CHECK_THAT(file_error(d, file_scene("meshes/sheet.obj", "meshes/none.obj")),
             StartsWith(at + "file: " + mesh_dir + "/none.obj: no such file"));
  CHECK_THAT(file_error(d, file_scene("meshes/sheet.obj", "meshes/quad.obj")),
             StartsWith(at + "file: " + mesh_dir + "/quad.obj: face 0 has 4 vertices"));
  CHECK_THAT(file_error(d, file_scene("material = \"cotton\"", "material = \"rubber\"")),
             StartsWith(at + "file: a file mesh is cloth (tetrahedral import is not supported)"));
  CHECK_THAT(file_error(d, file_scene("scale = 2", "scale = 0")),
             StartsWith(at + "scale: expected a number > 0, got 0"));
  CHECK_THAT(file_error(d, file_scene("file = \"meshes/sheet.obj\"", "file = 3")),
             StartsWith(at + "file: expected a string, got 3"));
  CHECK_THAT(file_error(d, file_scene("file = \"meshes/sheet.obj\"", "grid = {}")),
             StartsWith(at + "scale: only a 'file' mesh takes scale and translate"));
  CHECK_THAT(file_error(d, file_scene("file =", "grid = {}, file =")),
             StartsWith(d.path() + ":7: meshes[1]: expected exactly one of"));
  CHECK_THAT(
      file_error(d, file_scene("vertices = {2}", "vertices = {4}")),
      StartsWith(d.path() + ":11: pins[2].vertices[1]: expected a vertex index in [0, 3] of mesh 'sheet', got 4"));
}

TEST_CASE("render.scalar and render.speed_range: the choices, and errors naming the key", "[scene]") {
  const LoadedScene s = load_scene_source(
      edit("render = { every = 2,", "render = { scalar = \"stretch_v\", speed_range = {0, 2}, every = 2,"),
      "scene.lua");
  CHECK(s.scene.render.scalar == "stretch_v");
  REQUIRE(s.scene.render.speed_range);
  CHECK((*s.scene.render.speed_range)[1] == 2.0);
  auto error_of = [](const std::string& src) {
    try {
      load_scene_source(src, "scene.lua");
    } catch (const SceneError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  CHECK_THAT(
      error_of(edit("render = { every = 2,", "render = { scalar = \"heat\", every = 2,")),
      Contains(
          "render.scalar: expected \"strain\", \"stretch_u\", \"stretch_v\", \"shear\", \"speed\" or \"contacts\", "
          "got 'heat'"));
  CHECK_THAT(error_of(edit("render = { every = 2,", "render = { speed_range = {2, 1}, every = 2,")),
             Contains("render.speed_range: expected {lo, hi} with 0 <= lo < hi (m/s)"));
}

TEST_CASE("anisotropic strain_limits: warp, weft, shear and the warp direction, and errors naming the key", "[scene]") {
  const std::string woven =
      "stretch = 100, strain_limits = { warp = {0.99, 1.01}, weft = {0.97, 1.04}, shear = 0.3, "
      "warp_direction = {0, 1, 0} }";
  const LoadedScene s = load_scene_source(edit("stretch = 100", woven), "scene.lua");
  const MaterialDef& m = s.scene.sim.materials[0];
  REQUIRE(m.anisotropic);
  CHECK(m.anisotropic->warp == std::array<double, 2>{0.99, 1.01});
  CHECK(m.anisotropic->weft == std::array<double, 2>{0.97, 1.04});
  CHECK(m.anisotropic->shear == 0.3);
  CHECK(m.anisotropic->warp_direction == Vec3(0, 1, 0));
  // the envelope: sigma_min >= 0.97 - 0.3, sigma_max <= hypot(1.01, 1.04)
  REQUIRE(m.strain_limits);
  CHECK((*m.strain_limits)[0] == Approx(0.67));
  CHECK((*m.strain_limits)[1] == Approx(std::hypot(1.01, 1.04)));
  // the warp direction defaults to the rest x axis
  CHECK(load_scene_source(edit("stretch = 100",
                               "strain_limits = { warp = {0.99, 1.01}, weft = {0.99, 1.01}, "
                               "shear = 0.2 }"),
                          "scene.lua")
            .scene.sim.materials[0]
            .anisotropic->warp_direction == Vec3::UnitX());
  auto err = [&](const std::string& limits) { return error_of(edit("stretch = 100", "strain_limits = " + limits)); };
  CHECK_THAT(err("{ warp = {0.99, 1.01}, weft = {0.99, 1.01} }"),
             StartsWith("scene.lua:6: materials.cotton.strain_limits: missing key 'shear'"));
  CHECK_THAT(err("{ warp = {0.99, 1.01}, shear = 0.1 }"),
             StartsWith("scene.lua:6: materials.cotton.strain_limits: missing key 'weft'"));
  CHECK_THAT(err("{ warp = {1.01, 1.02}, weft = {0.99, 1.01}, shear = 0.1 }"),
             StartsWith("scene.lua:6: materials.cotton.strain_limits.warp: expected {lo, hi} with 0 < lo <= 1 <= hi"));
  CHECK_THAT(err("{ warp = {0.99, 1.01}, weft = {0.99, 1.01}, shear = 0.995 }"),
             StartsWith("scene.lua:6: materials.cotton.strain_limits.shear: expected a number >= 0 below the warp "
                        "and weft lower limits"));
  CHECK_THAT(err("{ warp = {0.99, 1.01}, weft = {0.99, 1.01}, shear = 0.1, warp_direction = {0, 0, 0} }"),
             StartsWith("scene.lua:6: materials.cotton.strain_limits.warp_direction: expected a nonzero list"));
  CHECK_THAT(err("{ warp = {0.99, 1.01}, weft = {0.99, 1.01}, shear = 0.1, weave = 1 }"),
             StartsWith("scene.lua:6: materials.cotton.strain_limits.weave: unknown key"));
  CHECK_THAT(err("{0.9}"), StartsWith("scene.lua:6: materials.cotton.strain_limits: expected {s_min, s_max}") &&
                               Contains("or {warp = {lo, hi}, weft = {lo, hi}, shear = s}"));
  // a solid takes no threads; narain cannot project them
  CHECK_THAT(error_of(edit("poisson = 0.3",
                           "poisson = 0.3, strain_limits = { warp = {0.99, 1.01}, weft = {0.99, "
                           "1.01}, shear = 0.1 }")),
             StartsWith("scene.lua:7: materials.rubber.strain_limits: anisotropic limits (warp, weft, shear) are for "
                        "cloth"));
  CHECK_THAT(error_of(edit("stretch = 100",
                           "strain_limits = { warp = {0.99, 1.01}, weft = {0.99, 1.01}, shear = "
                           "0.1 }, strain_limiting = { solver = \"narain\" }")),
             Contains("anisotropic strain_limits need solver ipm or sdpa, not 'narain'"));
  // a warp direction along a sheet's normal leaves it no warp
  CHECK_THAT(error_of(edit("stretch = 100",
                           "strain_limits = { warp = {0.99, 1.01}, weft = {0.99, 1.01}, shear = "
                           "0.1, warp_direction = {0, 0, 1} }")),
             Contains("strain_limits.warp_direction is normal to triangle 1 of the mesh"));
}

TEST_CASE("material presets: a preset's fit, overridden key by key, or named directly by a mesh", "[scene]") {
  const ClothParams denim = fit_fabric(*find_fabric("11oz-black-denim")).cloth;
  {
    // the preset's density, stretch, shear and bend; the table's own keys win; kind may be left out
    const LoadedScene s = load_scene_source(
        edit("kind = \"cloth\", density = 0.2, stretch = 100", "preset = \"11oz-black-denim\", bend = 2e-5"),
        "scene.lua");
    const MaterialDef& m = s.scene.sim.materials[0];
    CHECK(m.preset == "11oz-black-denim");
    CHECK(m.kind == MaterialKind::Cloth);
    CHECK(m.cloth.density == denim.density);
    CHECK(m.cloth.stretch == denim.stretch);
    CHECK(m.cloth.shear == denim.shear);
    CHECK(m.cloth.bend == 2e-5);
  }
  {
    // a mesh may name a preset that the scene does not define: it is used as it is
    const LoadedScene s =
        load_scene_source(edit("material = \"cotton\"", "material = \"gray-interlock\""), "scene.lua");
    const auto& mats = s.scene.sim.materials;
    const MaterialDef& m = mats[s.scene.sim.meshes[0].material];
    CHECK(m.name == "gray-interlock");
    CHECK(m.preset == "gray-interlock");
    CHECK(m.cloth.bend == fit_fabric(*find_fabric("gray-interlock")).cloth.bend);
    CHECK_FALSE(m.strain_limits);
  }
  CHECK_THAT(
      error_of(edit("kind = \"cloth\", density = 0.2", "preset = \"denim\", density = 0.2")),
      StartsWith("scene.lua:6: materials.cotton.preset: expected one of ivory-rib-knit, ") && Contains("got 'denim'"));
  CHECK_THAT(
      error_of(edit("kind = \"solid\", young = 1e5", "preset = \"royal-target\", kind = \"solid\", young = 1e5")),
      StartsWith("scene.lua:7: materials.rubber.kind: expected \"cloth\" (a preset is a cloth), got 'solid'"));
  CHECK_THAT(error_of(edit("kind = \"cloth\", density = 0.2", "density = 0.2")),
             StartsWith("scene.lua:6: materials.cotton: missing key 'kind'"));
}
