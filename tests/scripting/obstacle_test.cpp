// Obstacles and collision settings in scenes: every shape loads with its parameters, on_step moves
// obstacles, and bad input names file:line and the key.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "scripting/scene.hpp"

using namespace taut;
using Catch::Matchers::StartsWith;

namespace {

// A scene directory with a closed tetrahedron mesh (outward faces) for hull and mesh obstacles.
struct ObstacleDir {
  std::filesystem::path dir;
  ObstacleDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "taut-obstacle-XXXXXX").string();
    dir = mkdtemp(tmpl.data());
    std::filesystem::create_directory(dir / "meshes");
    std::ofstream(dir / "meshes" / "tet.obj")
        << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  }
  ~ObstacleDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  std::string path() const { return (dir / "scene.lua").string(); }
};

// line numbers matter: the error tests name them
const std::string kScene = R"(return {
  materials = { cotton = { kind = "cloth" } },
  meshes = {
    { name = "sheet", material = "cotton", grid = { resolution = {2, 2} } },
  },
  pins = { { name = "corner", mesh = "sheet", vertices = {0} } },
  obstacles = {
    { name = "ball", sphere = { radius = 0.25 }, position = {0, -1, 0},
      velocity = {0, 0.5, 0}, angular_velocity = {0, 1, 0} },
    { name = "crate", box = { size = {0.4, 0.2, 0.6} }, position = {1, 0, 0},
      rotation = { axis = {0, 0, 2}, angle = 0.5 } },
    { name = "rod", capsule = { radius = 0.05, length = 0.8 } },
    { name = "rock", hull = { file = "meshes/tet.obj", scale = 2, translate = {0, 0, 1} } },
    { name = "floor", mesh = { file = "meshes/tet.obj" } },
  },
  collisions = { response = "iiz", thickness = 2e-3, self = false, max_iterations = 5, failsafe = false,
                 allow_remaining = true },
  render = false,
})";

std::string edited(const std::string& from, const std::string& to) {
  std::string s = kScene;
  const size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

// The text of kScene from `from` up to `to`.
std::string section(const std::string& from, const std::string& to) {
  const size_t a = kScene.find(from), b = kScene.find(to);
  REQUIRE(a < b);
  REQUIRE(b != std::string::npos);
  return kScene.substr(a, b - a);
}

std::string error_in(const ObstacleDir& d, const std::string& source) {
  try {
    load_scene_source(source, d.path());
  } catch (const SceneError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("every obstacle shape loads with its parameters", "[scene][obstacles]") {
  ObstacleDir d;
  const LoadedScene s = load_scene_source(kScene, d.path());
  const auto& obs = s.scene.sim.obstacles;
  REQUIRE(obs.size() == 5);

  CHECK(obs[0].name == "ball");
  CHECK(obs[0].shape.kind == ShapeKind::Sphere);
  CHECK(obs[0].shape.radius == 0.25);
  CHECK(obs[0].position == Vec3(0, -1, 0));
  CHECK(obs[0].velocity == Vec3(0, 0.5, 0));
  CHECK(obs[0].angular_velocity == Vec3(0, 1, 0));
  CHECK(obs[0].angle == 0.0);  // default orientation

  CHECK(obs[1].shape.kind == ShapeKind::Box);
  CHECK(obs[1].shape.size == Vec3(0.4, 0.2, 0.6));
  CHECK(obs[1].position == Vec3(1, 0, 0));
  CHECK(obs[1].axis == Vec3(0, 0, 2));
  CHECK(obs[1].angle == 0.5);
  CHECK(obs[1].velocity == Vec3::Zero());

  CHECK(obs[2].shape.kind == ShapeKind::Capsule);
  CHECK(obs[2].shape.radius == 0.05);
  CHECK(obs[2].shape.length == 0.8);

  // hull and mesh: read at load time, relative to the scene, scaled and translated
  CHECK(obs[3].shape.kind == ShapeKind::Hull);
  CHECK(obs[3].shape.file.path == (d.dir / "meshes" / "tet.obj").string());
  CHECK(obs[3].shape.file.scale == 2);
  REQUIRE(obs[3].shape.file.mesh.x.rows() == 4);
  CHECK(obs[3].shape.file.mesh.f.rows() == 4);
  CHECK(obs[3].shape.file.mesh.x.col(0).maxCoeff() == 2);
  CHECK(obs[3].shape.file.mesh.x.col(2).minCoeff() == 1);
  CHECK(obs[4].shape.kind == ShapeKind::Mesh);
  CHECK(obs[4].shape.file.mesh.x.col(0).maxCoeff() == 1);

  REQUIRE(s.scene.sim.collisions);
  const CollisionDef& c = *s.scene.sim.collisions;
  CHECK(c.response == "iiz");
  CHECK(c.thickness == 2e-3);
  CHECK_FALSE(c.self);
  CHECK(c.max_iterations == 5);
  CHECK_FALSE(c.failsafe);
  CHECK(c.allow_remaining);
  CHECK(c.alternations == CollisionDef{}.alternations);
  CHECK(c.resting);  // the default

  const Model model = build_model(s.scene.sim);
  REQUIRE(model.obstacles.size() == 5);
  CHECK(model.obstacles[0].convex);
  CHECK_FALSE(model.obstacles[4].convex);  // a mesh obstacle
  CHECK(model.obstacles[1].pose0.t == Vec3(1, 0, 0));
  CHECK(model.obstacles[3].body.x.rows() == 4);
  REQUIRE(model.collisions);
  CHECK(model.collisions->response == "iiz");
}

TEST_CASE("collisions: an empty table, or obstacles alone, give the defaults", "[scene][obstacles]") {
  ObstacleDir d;
  const std::string collisions = section("collisions =", "render =");
  const LoadedScene empty = load_scene_source(edited(collisions, "collisions = {},\n  "), d.path());
  REQUIRE(empty.scene.sim.collisions);
  CHECK(empty.scene.sim.collisions->response == CollisionDef{}.response);
  CHECK(empty.scene.sim.collisions->thickness == CollisionDef{}.thickness);
  CHECK(empty.scene.sim.collisions->self == CollisionDef{}.self);

  // no table: the loader leaves it unset, build_model gives the obstacles the default settings
  const LoadedScene none = load_scene_source(edited(collisions, ""), d.path());
  CHECK_FALSE(none.scene.sim.collisions);
  const Model model = build_model(none.scene.sim);
  REQUIRE(model.collisions);
  CHECK(model.collisions->response == "sdp");

  // neither: no collision handling at all
  const std::string obstacles = section("obstacles =", "collisions =");
  const LoadedScene plain = load_scene_source(edited(obstacles + collisions, ""), d.path());
  CHECK(plain.scene.sim.obstacles.empty());
  CHECK_FALSE(plain.scene.sim.collisions);
  CHECK_FALSE(build_model(plain.scene.sim).collisions);
}

TEST_CASE("on_step moves obstacles and pins: the transforms reach the state", "[scene][obstacles]") {
  ObstacleDir d;
  LoadedScene s = load_scene_source(edited("render = false,", R"(render = false,
  on_step = function(t, step)
    return { rod = { translate = {t, 0, 0}, rotate = { axis = {0, 0, 1}, angle = math.pi / 2, center = {0, 1, 0} } },
             corner = { translate = {0, t, 0} } }
  end,)"),
                                    d.path());
  REQUIRE(s.script->has_on_step());
  const ScriptMotion motion = s.script->on_step(0.5, 3);
  REQUIRE(motion.obstacles.size() == 1);
  CHECK(motion.obstacles[0].first == 2);  // rod
  REQUIRE(motion.pins.size() == 1);
  CHECK(motion.pins[0].first == 0);

  const Model model = build_model(s.scene.sim);
  State state = initial_state(model);
  motion.apply(model, state);
  // the rod starts at the origin: a quarter turn about (0, 1, 0) takes it to (1, 1, 0), then + (0.5, 0, 0)
  CHECK(state.obstacle_target[2].t.isApprox(Vec3(1.5, 1, 0)));
  CHECK(state.obstacle_target[2].R.isApprox(Mat3(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()))));
  CHECK(state.obstacle_scripted[2] == 1);
  CHECK(state.obstacle_scripted[0] == 0);
  CHECK(state.obstacle_target[0].t == Vec3(0, -1, 0));  // untouched
  const int pinned = model.pins[0].vertices[0];
  CHECK(state.target(pinned, 1) == Approx(model.X(pinned, 1) + 0.5));

  // a bad result names the line where on_step is defined
  const std::string bad_source =
      edited("render = false,", "render = false,\n  on_step = function(t, step) return { wall = {} } end,");
  const std::string line =
      std::to_string(std::count(bad_source.begin(), bad_source.begin() + long(bad_source.find("on_step")), '\n') + 1);
  LoadedScene bad = load_scene_source(bad_source, d.path());
  CHECK_THROWS_WITH(
      bad.script->on_step(0.01, 0),
      StartsWith(d.path() + ":" + line + ": on_step at step 0: wall: not a pin or obstacle of this scene"));
  LoadedScene bad_tf = load_scene_source(
      edited("render = false,",
             "render = false,\n  on_step = function(t, step) return { ball = { translate = {1, 2} } } end,"),
      d.path());
  CHECK_THROWS_WITH(
      bad_tf.script->on_step(0.01, 4),
      StartsWith(d.path() + ":" + line + ": on_step at step 4: ball.translate: expected a list of three numbers (m)"));
}

TEST_CASE("obstacle and collision errors name file:line, the key and what was expected", "[scene][obstacles]") {
  ObstacleDir d;
  const std::string at = d.path() + ":";
  // two shapes, no shape
  CHECK_THAT(error_in(d, edited("sphere = { radius = 0.25 },", "sphere = { radius = 0.25 },\n box = {},")),
             StartsWith(at + "9: obstacles[1].box: a second shape (the obstacle already has 'sphere'; expected "
                             "exactly one of sphere, box, capsule, hull, mesh, plane)"));
  CHECK_THAT(
      error_in(d, edited("{ name = \"rod\", capsule = { radius = 0.05, length = 0.8 } },", "{ name = \"rod\" },")),
      StartsWith(at + "12: obstacles[3]: missing its shape (expected exactly one of sphere, box, capsule"));
  // shape parameters
  CHECK_THAT(error_in(d, edited("radius = 0.25", "radius = -1")),
             StartsWith(at + "8: obstacles[1].sphere.radius: expected a number > 0 (m), got -1"));
  CHECK_THAT(error_in(d, edited("radius = 0.25", "radius = 0.25, size = {1, 1, 1}")),
             StartsWith(at + "8: obstacles[1].sphere.size: unknown key (expected one of: radius)"));
  CHECK_THAT(error_in(d, edited("length = 0.8", "length = -0.1")),
             StartsWith(at + "12: obstacles[3].capsule.length: expected a number >= 0 (m), got -0.1"));
  CHECK_THAT(error_in(d, edited("size = {0.4, 0.2, 0.6}", "size = {0.4, 0, 0.6}")),
             StartsWith(at + "10: obstacles[2].box.size: expected three numbers > 0 {x, y, z} (m)"));
  CHECK_THAT(error_in(d, edited("sphere = { radius = 0.25 }", "sphere = 0.25")),
             StartsWith(at + "8: obstacles[1].sphere: expected a table, got 0.25"));
  // hull and mesh files: the scene line and the file's problem
  const std::string none = (d.dir / "meshes" / "none.obj").string();
  CHECK_THAT(error_in(d, edited("hull = { file = \"meshes/tet.obj\"", "hull = { file = \"meshes/none.obj\"")),
             StartsWith(at + "13: obstacles[4].hull.file: " + none + ": no such file"));
  CHECK_THAT(error_in(d, edited("mesh = { file = \"meshes/tet.obj\" }", "mesh = { scale = 2 }")),
             StartsWith(at + "14: obstacles[5].mesh: missing key 'file'"));
  CHECK_THAT(error_in(d, edited("scale = 2", "scale = 0")),
             StartsWith(at + "13: obstacles[4].hull.scale: expected a number > 0, got 0"));
  // placement and motion
  CHECK_THAT(error_in(d, edited("axis = {0, 0, 2}", "axis = {0, 0, 0}")),
             StartsWith(at + "11: obstacles[2].rotation.axis: expected a non-zero vector {x, y, z}"));
  CHECK_THAT(error_in(d, edited("angle = 0.5", "angle = 0.5, centre = {0, 0, 0}")),
             StartsWith(at + "11: obstacles[2].rotation.centre: unknown key (expected one of: axis, angle)"));
  CHECK_THAT(error_in(d, edited("velocity = {0, 0.5, 0}", "velocity = {0, 0.5}")),
             StartsWith(at + "9: obstacles[1].velocity: expected a list of three numbers {x, y, z} (m/s)"));
  CHECK_THAT(error_in(d, edited("position = {0, -1, 0}", "positon = {0, -1, 0}")),
             StartsWith(at + "8: obstacles[1].positon: unknown key (expected one of: name, sphere"));
  // names: required, unique, not a pin's
  CHECK_THAT(error_in(d, edited("name = \"ball\", ", "")), StartsWith(at + "8: obstacles[1]: missing key 'name'"));
  CHECK_THAT(error_in(d, edited("name = \"crate\"", "name = \"ball\"")),
             StartsWith(at + "10: obstacles[2].name: duplicate obstacle name 'ball'"));
  CHECK_THAT(error_in(d, edited("name = \"rod\"", "name = \"corner\"")),
             StartsWith(at + "12: obstacles[3].name: 'corner' is already a pin's name"));
  CHECK_THAT(error_in(d, edited("obstacles = {", "obstacles = { extra = {},")),
             StartsWith(at + "7: obstacles: expected a list of obstacles"));
  CHECK_THAT(error_in(d, edited("obstacles = {", "obstacles = { 3,")),
             StartsWith(at + "7: obstacles[1]: expected an obstacle table, got 3"));
  // collisions
  CHECK_THAT(
      error_in(d, edited("thickness = 2e-3", "thicknes = 2e-3")),
      StartsWith(at +
                 "16: collisions.thicknes: unknown key (expected one of: response, thickness, self, "
                 "max_iterations, failsafe, allow_remaining, with_strain, alternations, friction, trace, resting)"));
  CHECK_THAT(error_in(d, edited("response = \"iiz\"", "response = \"lcp\"")),
             StartsWith(at + "16: collisions.response: expected \"sdp\", \"iiz\" or \"iiz+sl\", got 'lcp'"));
  CHECK_FALSE(load_scene_source(edited("max_iterations = 5", "max_iterations = 5, resting = false"), d.path())
                  .scene.sim.collisions->resting);
  CHECK_THAT(error_in(d, edited("max_iterations = 5", "max_iterations = 5, resting = 1")),
             StartsWith(at + "16: collisions.resting: expected true or false, got 1"));
  CHECK_THAT(error_in(d, edited("max_iterations = 5", "max_iterations = 5, alternations = 0")),
             StartsWith(at + "16: collisions.alternations: expected an integer >= 1 (iiz+sl), got 0"));
  CHECK_THAT(error_in(d, edited("thickness = 2e-3", "thickness = 0")),
             StartsWith(at + "16: collisions.thickness: expected a number > 0 (m), got 0"));
  CHECK_THAT(error_in(d, edited("max_iterations = 5", "max_iterations = 0.5")),
             StartsWith(at + "16: collisions.max_iterations: expected an integer >= 1, got 0.5"));
  CHECK_THAT(error_in(d, edited("self = false", "self = 0")),
             StartsWith(at + "16: collisions.self: expected true or false, got 0"));
  CHECK_THAT(error_in(d, edited("allow_remaining = true", "allow_remaining = \"yes\"")),
             StartsWith(at + "17: collisions.allow_remaining: expected true or false, got 'yes'"));
  CHECK_THAT(error_in(d, edited(section("collisions =", "render ="), "collisions = true,\n  ")),
             StartsWith(at + "16: collisions: expected a table {response, thickness, self, ...}, got true"));
}

TEST_CASE("ground and plane: a floor and a tilted half-space as obstacles, with their errors", "[scene][obstacles]") {
  ObstacleDir d;
  const std::string at = d.path() + ":";
  const std::string ground = edited("  collisions = {", "  ground = { height = -0.5 },\n  collisions = {");
  const LoadedScene s = load_scene_source(ground, d.path());
  const ObstacleDef& g = s.scene.sim.obstacles.back();
  CHECK(g.name == "ground");
  CHECK(g.shape.kind == ShapeKind::Plane);
  CHECK(g.shape.ground);
  CHECK(g.shape.offset == -0.5);
  CHECK(g.shape.normal == Vec3::UnitY());
  REQUIRE(s.scene.render.ground_height);
  CHECK(*s.scene.render.ground_height == -0.5);  // drawn where it is
  const Model m = build_model(s.scene.sim);
  CHECK(!m.obstacles.back().convex);
  CHECK(m.obstacles.back().pose0.t.isApprox(Vec3(0, -0.5, 0)));

  const std::string ramp = edited("{ name = \"floor\", mesh = { file = \"meshes/tet.obj\" } },",
                                  "{ name = \"ramp\", plane = { normal = {0, 2, 1}, offset = 0.3 } },");
  const LoadedScene r = load_scene_source(ramp, d.path());
  const Model rm = build_model(r.scene.sim);
  const ObstacleInfo& o = rm.obstacles.back();
  CHECK(o.shape.kind == ShapeKind::Plane);
  CHECK(o.shape.normal.isApprox(Vec3(0, 2, 1).normalized()));
  CHECK(o.pose0.R.col(1).isApprox(Vec3(0, 2, 1).normalized()));  // body y along the normal
  CHECK(o.pose0.t.isApprox(0.3 * Vec3(0, 2, 1).normalized()));

  // no ground key, no floor: the drawn ground stays a drawing
  const LoadedScene plain = load_scene_source(kScene, d.path());
  for (const ObstacleDef& od : plain.scene.sim.obstacles) CHECK(od.shape.kind != ShapeKind::Plane);

  const LoadedScene f = load_scene_source(
      edited("  collisions = {", "  ground = { height = 0, friction = 0.5 },\n  collisions = { friction = 0.3,"),
      d.path());
  CHECK(f.scene.sim.obstacles.back().friction == 0.5);
  CHECK(f.scene.sim.obstacles.front().friction < 0);  // the ball: the scene's default
  REQUIRE(f.scene.sim.collisions);
  CHECK(f.scene.sim.collisions->friction == 0.3);
  CHECK_THAT(error_in(d, edited("  collisions = {", "  ground = { height = 0, friction = -0.5 },\n  collisions = {")),
             StartsWith(at + "16: ground.friction: expected a number >= 0 (Coulomb coefficient), got -0.5"));
  CHECK_THAT(error_in(d, edited("velocity = {0, 0.5, 0},", "velocity = {0, 0.5, 0}, friction = \"high\",")),
             StartsWith(at + "9: obstacles[1].friction: expected a number >= 0 (Coulomb coefficient), got 'high'"));
  CHECK_THAT(error_in(d, edited("  collisions = {", "  ground = { hieght = 0 },\n  collisions = {")),
             StartsWith(at + "16: ground.hieght: unknown key (expected one of: height, friction)"));
  CHECK_THAT(error_in(d, edited("  collisions = {", "  ground = 0,\n  collisions = {")),
             StartsWith(at + "16: ground: expected a table {height = h} (a solid floor at y = h), got 0"));
  std::string clash = edited("name = \"floor\"", "name = \"ground\"");
  clash.replace(clash.find("  collisions = {"), 0, "  ground = {},\n");
  CHECK_THAT(error_in(d, clash), StartsWith(at + "16: ground: the ground is an obstacle named 'ground', and that "
                                                 "name is already taken"));
  CHECK_THAT(error_in(d, edited("{ name = \"floor\", mesh = { file = \"meshes/tet.obj\" } },",
                                "{ name = \"ramp\", plane = { normal = {0, 0, 0} } },")),
             StartsWith(at + "14: obstacles[5].plane.normal: expected a non-zero vector {x, y, z}"));
  CHECK_THAT(error_in(d, edited("{ name = \"floor\", mesh = { file = \"meshes/tet.obj\" } },",
                                "{ name = \"ramp\", plane = { normal = {0, 1, 0} }, position = {0, 1, 0} },")),
             StartsWith(at + "14: obstacles[5].position: a plane is placed by its normal and offset"));
}
