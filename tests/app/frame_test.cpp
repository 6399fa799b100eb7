// From simulation state to a frame (app/frame.cpp): obstacles are drawn at their poses in their own
// colour and framed by the automatic camera; the overlay counts contacts.
#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <memory>
#include <optional>

#include "app/frame.hpp"
#include "render/headless.hpp"

using namespace taut;

namespace {

// a small sheet off to the side and a ball straight in front of the camera
const std::string kScene = R"(return {
  materials = { cotton = { kind = "cloth" } },
  meshes = {
    { name = "sheet", material = "cotton", grid = { size = {0.2, 0.2}, resolution = {2, 2}, center = {2, 1, 0} } },
  },
  obstacles = { { name = "ball", sphere = { radius = 0.5 }, position = {0, 0, 0} } },
  render = { width = 160, height = 120, overlay = false, ground = false,
             camera = { eye = {0, 0, 3}, target = {0, 0, 0} } },
})";

struct Loaded {
  LoadedScene scene;
  Model model;
  State state;
  explicit Loaded(const std::string& source)
      : scene(load_scene_source(source, "scene.lua")),
        model(build_model(scene.scene.sim)),
        state(initial_state(model)) {}
};

std::array<int, 3> pixel(const Image& img, int x, int y) {
  const size_t i = 4 * (size_t(y) * img.width + x);
  return {img.rgba[i], img.rgba[i + 1], img.rgba[i + 2]};
}

}  // namespace

TEST_CASE("draw_meshes appends every obstacle's body at its current pose", "[render][obstacles]") {
  Loaded l(kScene);
  std::vector<DrawMesh> meshes = draw_meshes(l.model, l.state);
  REQUIRE(meshes.size() == 2);
  CHECK_FALSE(meshes[0].obstacle);
  const DrawMesh& ball = meshes[1];
  CHECK(ball.obstacle);
  const TriMesh& body = l.model.obstacles[0].body;
  REQUIRE(ball.xyz.size() == size_t(3 * body.x.rows()));
  CHECK(ball.tris.size() == size_t(3 * body.f.rows()));
  for (Eigen::Index v = 0; v < body.x.rows(); ++v)
    CHECK(Vec3(ball.xyz[3 * v], ball.xyz[3 * v + 1], ball.xyz[3 * v + 2]).norm() == Approx(0.5).epsilon(1e-5));

  // world = R * body + t, with the pose the state holds (the stepper moves it there)
  l.state.obstacles[0].R = Eigen::AngleAxisd(0.3, Vec3::UnitX()).toRotationMatrix();
  l.state.obstacles[0].t = Vec3(1, 2, 3);
  meshes = draw_meshes(l.model, l.state);
  for (Eigen::Index v = 0; v < body.x.rows(); v += 17) {
    const Vec3 want = l.state.obstacles[0].apply(body.x.row(v).transpose());
    CHECK((Vec3(meshes[1].xyz[3 * v], meshes[1].xyz[3 * v + 1], meshes[1].xyz[3 * v + 2]) - want).norm() < 1e-6);
  }
}

TEST_CASE("the automatic camera frames obstacles and the ground stays below them", "[render][obstacles]") {
  std::string source = kScene;
  source.replace(source.find("position = {0, 0, 0}"), 20, "position = {0, -3, 0}");
  const std::string camera = "camera = { eye = {0, 0, 3}, target = {0, 0, 0} }";
  source.replace(source.find(camera), camera.size(), "camera = {}");
  Loaded l(source);
  const FrameSpec spec = frame_spec(l.scene.scene, l.model);
  // the sheet alone would put the ground at 1 - 1.05 * 0.2; the ball reaches down to -3.5
  CHECK(spec.ground_height < -3.5f);
  CHECK(spec.ground_height > -3.6f);
  // framed on the box around both: centre between the ball's bottom and the sheet's top
  CHECK(spec.camera.target[1] == Approx(0.5 * (-3.5 + 1.1)).epsilon(1e-4));
  CHECK(spec.camera.target[0] == Approx(0.5 * (-0.5 + 2.1)).epsilon(1e-4));
}

std::string at_size(int w, int h) {
  std::string s = kScene;
  const std::string from = "width = 160, height = 120";
  return s.replace(s.find(from), from.size(), "width = " + std::to_string(w) + ", height = " + std::to_string(h));
}

TEST_CASE("the overlay shows contacts only while collisions are active", "[render][obstacles]") {
  Loaded l(at_size(1280, 720));
  OverlayStats s;
  s.step = 4;
  auto contacts = [&]() -> std::optional<std::string> {
    const Overlay o = make_overlay(l.scene.scene, s);
    for (const auto& [k, v] : o.rows)
      if (k == "contacts") return v;
    return std::nullopt;
  };
  CHECK_FALSE(contacts());
  s.collisions.active = true;
  s.collisions.detected = 12;
  s.collisions.remaining = 0;
  s.collisions.iterations = 3;
  CHECK(contacts() == "12 found, 0 left, 3 it.");
  s.collisions.failsafe = true;
  s.collisions.remaining = 2;
  CHECK(contacts() == "12 found, 2 left, 3 it., fail-safe");
  s.step = 0;  // the initial frame has no step report
  CHECK_FALSE(contacts());
}

TEST_CASE("an obstacle is drawn, shaded in the obstacle colour", "[render][obstacles]") {
  std::unique_ptr<HeadlessContext> ctx;
  try {
    ctx = HeadlessContext::create();
  } catch (const RenderError& e) {
    FAIL("no headless GL context: " << e.what());
  }
  Loaded l(kScene);
  Renderer r;
  const FrameSpec spec = frame_spec(l.scene.scene, l.model);
  std::vector<DrawMesh> meshes = draw_meshes(l.model, l.state);
  const Image img = r.render(meshes, spec, nullptr);
  const auto bg = pixel(img, 2, 2), c = pixel(img, img.width / 2, img.height / 2);
  INFO("background " << bg[0] << " " << bg[1] << " " << bg[2] << ", centre " << c[0] << " " << c[1] << " " << c[2]);
  CHECK(std::abs(c[0] - bg[0]) + std::abs(c[1] - bg[1]) + std::abs(c[2] - bg[2]) > 60);
  // warm grey: red over green over blue, as in kObstacleColour, and nothing like the heatmap's white
  CHECK(c[0] > c[1]);
  CHECK(c[1] > c[2]);
  CHECK(c[0] - c[2] > 15);
  const double ratio = double(c[0]) / c[2], want = kObstacleColour[0] / kObstacleColour[2];
  CHECK(ratio == Approx(want).epsilon(0.1));

  // the same triangles as a simulated mesh are coloured by the heatmap (white at rest)
  meshes[1].obstacle = false;
  meshes[1].strain.assign(meshes[1].tris.size() / 3, 1.0f);
  const auto w = pixel(r.render(meshes, spec, nullptr), img.width / 2, img.height / 2);
  CHECK(std::abs(w[0] - w[2]) < 8);
}

TEST_CASE("the overlay and colour bar cover at most 15% of a 480 x 360 frame, and scale with it", "[render]") {
  std::unique_ptr<HeadlessContext> ctx;
  try {
    ctx = HeadlessContext::create();
  } catch (const RenderError& e) {
    FAIL("no headless GL context: " << e.what());
  }
  Renderer r;
  // the share of pixels the overlay changes: a frame with it against the same frame without
  auto covered = [&](int w, int h) {
    Loaded l(at_size(w, h));
    OverlayStats s;
    s.step = 40;
    s.t = 0.4;
    s.strain.max_sigma = 1.0499;
    s.strain.min_sigma = 0.9512;
    s.strain.max_violation = 0.0;
    s.limiting.active = true;
    s.limiting.solver = "ipm";
    s.limiting.mode = "auto";
    s.limiting.mode_used = "local";
    s.limiting.iterations = 12;
    s.collisions.active = true;
    s.collisions.detected = 289;
    s.wall = {{"integrate", 0.01}, {"strain", 0.002}, {"collide", 0.03}, {"finish", 0.0}, {"measure", 0.001}};
    const Overlay o = make_overlay(l.scene.scene, s);
    const FrameSpec spec = frame_spec(l.scene.scene, l.model);
    const std::vector<DrawMesh> meshes = draw_meshes(l.model, l.state);
    const Image with = r.render(meshes, spec, &o), without = r.render(meshes, spec, nullptr);
    long changed = 0;
    for (size_t i = 0; i < with.rgba.size(); i += 4)
      changed += with.rgba[i] != without.rgba[i] || with.rgba[i + 1] != without.rgba[i + 1] ||
                 with.rgba[i + 2] != without.rgba[i + 2];
    return double(changed) / (double(w) * h);
  };
  const double small = covered(480, 360), large = covered(1280, 720);
  INFO("covered: " << small << " at 480 x 360, " << large << " at 1280 x 720");
  CHECK(small <= 0.15);
  CHECK(small > 0.03);  // it is drawn (the stats and the bar with its legend)
  CHECK(large <= 0.25);
}

TEST_CASE("the compact overlay of small frames keeps the figures that say whether a frame holds", "[render]") {
  Loaded l(at_size(480, 360));
  OverlayStats s;
  s.step = 3;
  s.t = 0.03;
  s.strain.max_violation = 2e-3;
  s.strain.flipped = 1;
  const Overlay o = make_overlay(l.scene.scene, s);
  std::vector<std::string> keys;
  for (const auto& [k, v] : o.rows) keys.push_back(k);
  CHECK(keys == std::vector<std::string>{"step", "strain", "violation"});
  CHECK(o.rows[2].second == "2.0e-03, 1 flipped");
}

TEST_CASE("render.scalar: stretch along u and v and speed per face, with their legends", "[render]") {
  // a 4 x 4 sheet in the XZ plane, stretched 10% along x, moving at (3, 4, 0) m/s
  const std::string scene = R"(return {
  materials = { cotton = { kind = "cloth" } },
  meshes = { { name = "sheet", material = "cotton", grid = { size = {1, 1}, resolution = {4, 4}, plane = "xz" } } },
  render = { width = 160, height = 120, scalar = "speed" },
})";
  Loaded l(scene);
  l.state.x.col(0) *= 1.1;
  l.state.v.rowwise() = Eigen::RowVector3d(3, 4, 0);
  StrainStats stats;
  measure_state(l.model, l.state, stats);  // "strain" shows what the last measure found
  for (const char* which : {"stretch_u", "stretch_v", "speed", "strain"}) {
    const std::vector<DrawMesh> m = draw_meshes(l.model, l.state, which);
    REQUIRE(m.size() == 1);
    const float want = std::string(which) == "stretch_u" ? 1.1f
                       : std::string(which) == "speed"   ? 5.0f
                       : std::string(which) == "strain"  ? 1.1f
                                                         : 1.0f;
    INFO(which);
    for (float v : m[0].strain) CHECK(v == Approx(want).epsilon(1e-6));
  }
  // "contacts": the faces with a vertex in the step's contacts (vertex 0: the corner's two faces
  // or one, depending on the grid's diagonal)
  const std::vector<DrawMesh> c = draw_meshes(l.model, l.state, "contacts", {0});
  int marked = 0;
  for (size_t f = 0; f < c[0].strain.size(); ++f) {
    const bool has0 = c[0].tris[3 * f] == 0 || c[0].tris[3 * f + 1] == 0 || c[0].tris[3 * f + 2] == 0;
    CHECK(c[0].strain[f] == (has0 ? 1.0f : 0.0f));
    marked += has0;
  }
  CHECK(marked >= 1);
  // the speed legend: "speed, m/s", white to red from 0 to the frame's fastest face
  FrameSpec spec = frame_spec(l.scene.scene, l.model);
  CHECK(spec.scalar_label == "speed, m/s");
  CHECK(spec.sequential);
  fit_scalar_range(spec, l.scene.scene.render, draw_meshes(l.model, l.state, "speed"));
  CHECK(spec.strain_lo == 0.0f);
  CHECK(spec.strain_hi == Approx(5.0f));
  const auto white = scalar_colour(0.0f, spec), red = scalar_colour(5.0f, spec);
  CHECK(white[0] > 0.9f);
  CHECK(white[2] > 0.9f);
  CHECK(red[0] > 0.8f);
  CHECK(red[2] < 0.2f);
}

TEST_CASE("render.scalar: a woven cloth's warp, weft and shear, with the shear's legend", "[render]") {
  // a 4 x 4 sheet in the XY plane, its warp along y, mapped by [[1, 0.2], [0.2, 1.1]]: warp |F e_y|
  // = |(0.2, 1.1)|, weft (across, -x) |(1, 0.2)|, shear a^T S b of that symmetric S = -0.2 (b = -x)
  const std::string scene = R"(return {
  materials = { cotton = { kind = "cloth",
    strain_limits = { warp = {0.95, 1.2}, weft = {0.9, 1.1}, shear = 0.4, warp_direction = {0, 1, 0} } } },
  meshes = { { name = "sheet", material = "cotton", grid = { size = {1, 1}, resolution = {4, 4}, plane = "xy" } } },
  render = { width = 160, height = 120, scalar = "shear" },
})";
  Loaded l(scene);
  for (int i = 0; i < l.state.x.rows(); ++i) {
    const double x = l.model.X(i, 0), y = l.model.X(i, 1);
    l.state.x.row(i) << x + 0.2 * y, 0.2 * x + 1.1 * y, 0.0;
  }
  StrainStats stats;
  measure_state(l.model, l.state, stats);
  REQUIRE(stats.threads);
  CHECK((*stats.threads)[2] == Approx(0.2).epsilon(1e-9));
  const double warp = std::hypot(0.2, 1.1), weft = std::hypot(1.0, 0.2);
  for (const auto& [which, want] : {std::pair{"stretch_u", warp}, std::pair{"stretch_v", weft}, std::pair{"shear", 0.2},
                                    std::pair{"strain", warp}}) {
    const std::vector<DrawMesh> m = draw_meshes(l.model, l.state, which);
    INFO(which);
    for (float v : m[0].strain) CHECK(v == Approx(want).epsilon(1e-6));
  }
  const FrameSpec spec = frame_spec(l.scene.scene, l.model);
  CHECK(spec.scalar_label == "shear");
  CHECK(spec.sequential);
  CHECK(spec.strain_lo == 0.0f);
  CHECK(spec.strain_hi == Approx(0.4f));
}
