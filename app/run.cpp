#include "app/run.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "app/frame.hpp"
#include "app/report.hpp"
#include "app/simulation.hpp"
#include "app/util.hpp"
#include "engine/mesh/export.hpp"
#include "render/headless.hpp"
#include "render/renderer.hpp"

namespace fs = std::filesystem;

namespace taut {

namespace {

// The contact sheet holds at most this many tiles, each about this many pixels wide.
constexpr int kSheetTiles = 64;
constexpr int kTileWidth = 320;

// Frames left by an earlier run in the same directory would mix with this run's.
void remove_stale_files(const fs::path& dir, const std::regex& name) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file(ec) && std::regex_match(e.path().filename().string(), name)) fs::remove(e.path(), ec);
}

// A failure of one of the run's outputs (not of a step): names its stage.
struct OutputError : std::runtime_error {
  OutputError(std::string stage, const std::string& what) : std::runtime_error(what), stage(std::move(stage)) {}
  std::string stage;
};

// The simulated surfaces: a cloth's triangles, a solid's boundary faces, each with only the vertices
// its faces use (a cloth keeps its own vertex order, so indices match the scene's).
std::vector<ExportMesh> export_meshes(const Model& model, const State& state) {
  std::vector<ExportMesh> out;
  for (const MeshInfo& mesh : model.meshes) {
    std::vector<int> local(mesh.num_vertices, -1);
    for (Eigen::Index f = 0; f < mesh.surface.rows(); ++f)
      for (int c = 0; c < 3; ++c) local[mesh.surface(f, c) - mesh.first_vertex] = 0;
    int n = 0;
    for (int& l : local)
      if (l == 0) l = n++;
    ExportMesh e;
    e.name = mesh.name;
    e.x.resize(n, 3);
    for (int i = 0; i < mesh.num_vertices; ++i)
      if (local[i] >= 0) e.x.row(local[i]) = state.x.row(mesh.first_vertex + i);
    e.f.resize(mesh.surface.rows(), 3);
    for (Eigen::Index f = 0; f < mesh.surface.rows(); ++f)
      for (int c = 0; c < 3; ++c) e.f(f, c) = local[mesh.surface(f, c) - mesh.first_vertex];
    out.push_back(std::move(e));
  }
  return out;
}

// Frame images: the GL context (made only when a run writes images), the renderer and the
// contact sheet's thumbnails.
class FrameWriter {
 public:
  FrameWriter(const RunOptions& opt, const fs::path& dir) : opt_(opt), dir_(dir) {}
  void open(const Scene& scene, const Model& model) {
    gl_ = HeadlessContext::create();
    renderer_ = std::make_unique<Renderer>();
    spec_ = frame_spec(scene, model);
  }
  bool is_open() const { return bool(renderer_); }
  // Renders the state with `ov` on the overlay; writes it or hands it to opt.on_frame.
  void write(const Scene& scene, const Model& model, const State& state, OverlayStats& ov) {
    Stopwatch clock;
    ov.frame = count_;
    ov.step = state.step;
    ov.t = state.t;
    const Overlay overlay = make_overlay(scene, ov);
    const Image img = renderer_->render(draw_meshes(model, state), spec_, scene.render.overlay ? &overlay : nullptr);
    render_s_.push_back(clock.seconds());
    clock.restart();
    if (opt_.on_frame) {
      opt_.on_frame(count_, img);
    } else {
      char name[32];
      std::snprintf(name, sizeof name, "%04d.png", count_);
      write_png((dir_ / name).string(), img);
    }
    write_s_.push_back(clock.seconds());
    if (opt_.contact_sheet) thumbs_.push_back(downscale(img, std::max(1, (img.width + kTileWidth - 1) / kTileWidth)));
    ++count_;
  }
  // At most kSheetTiles tiles, evenly spaced over the run with the first and last frames; returns
  // the report's summary of it (null when there is none).
  nlohmann::json write_contact_sheet(const fs::path& out) {
    if (!opt_.contact_sheet || thumbs_.empty()) return nullptr;
    const int n = int(thumbs_.size()), shown = std::min(n, kSheetTiles);
    std::vector<Image> tiles;
    nlohmann::json which = nlohmann::json::array();
    for (int k = 0; k < shown; ++k) {
      const int f = shown == 1 ? 0 : int(std::lround(double(k) * (n - 1) / (shown - 1)));
      tiles.push_back(std::move(thumbs_[f]));
      which.push_back(f);
    }
    const int columns = int(std::ceil(std::sqrt(double(shown))));
    write_png((out / "contact_sheet.png").string(), tile_images(tiles, columns));
    return {{"file", "contact_sheet.png"}, {"columns", columns}, {"frames", which}};
  }
  int count() const { return count_; }
  double last_render_s() const { return render_s_.back(); }
  double last_write_s() const { return write_s_.back(); }
  void summarise(nlohmann::json& summary) const {
    if (count_ > 0) summary["frame_s"] = {{"render_median", median(render_s_)}, {"write_median", median(write_s_)}};
    if (gl_) summary["renderer"] = gl_->description();
  }

 private:
  const RunOptions& opt_;
  fs::path dir_;
  std::unique_ptr<HeadlessContext> gl_;
  std::unique_ptr<Renderer> renderer_;
  FrameSpec spec_;
  int count_ = 0;
  std::vector<double> render_s_, write_s_;
  std::vector<Image> thumbs_;
};

// --export: every simulated mesh at each frame, with or without images.
class MeshExporter {
 public:
  MeshExporter(std::string ext, const fs::path& dir) : ext_(std::move(ext)), dir_(dir) {}
  bool enabled() const { return !ext_.empty(); }
  void write(const Model& model, const State& state) {
    if (!enabled()) return;
    char name[32];
    std::snprintf(name, sizeof name, "%04d.%s", count_, ext_.c_str());
    try {
      write_meshes((dir_ / name).string(), export_meshes(model, state),
                   ext_ == "ply" ? MeshFormat::Ply : MeshFormat::Obj);
    } catch (const std::runtime_error& e) {
      throw OutputError("export", e.what());
    }
    ++count_;
  }
  int count() const { return count_; }

 private:
  std::string ext_;
  fs::path dir_;
  int count_ = 0;
};

// Creates OUT (and its frames/ and meshes/ as the run needs them) and clears what an earlier run
// left there; an empty string, or why it could not.
std::string prepare_output(const RunOptions& opt, bool frames_to_disk) {
  const fs::path out(opt.out);
  std::error_code ec;
  fs::create_directories(frames_to_disk ? out / "frames" : out, ec);
  if (!ec && !opt.export_format.empty()) fs::create_directories(out / "meshes", ec);
  if (ec || !fs::is_directory(out)) return "--out " + opt.out + ": cannot create directory: " + ec.message();
  if (frames_to_disk) remove_stale_files(out / "frames", std::regex(R"(\d{4,}\.png(\.part)?)"));
  if (!opt.export_format.empty()) remove_stale_files(out / "meshes", std::regex(R"(\d{4,}\.(obj|ply)(\.part)?)"));
  return "";
}

// One line per step whose verdict broke a guarantee: which, by how much, where, and what the step used.
void warn_degraded(const StepReport& r) {
  std::string used;
  for (const std::string& u : r.verdict.used) used += (used.empty() ? "; it used " : ", ") + u;
  std::fprintf(stderr, "taut: warning: step %d: %s%s\n", r.step, r.verdict.broken().c_str(), used.c_str());
}

void warn_newton_cap(const StepReport& r, const Model& model) {
  std::fprintf(stderr,
               "taut: warning: step %d: Newton stopped at newton.max_iterations = %d (last update %.3g m/s, "
               "tolerance %.3g m/s); the step is kept, see newton.capped in the report\n",
               r.step, model.newton.max_iterations, r.newton.update, model.newton.tolerance);
}

}  // namespace

// Load, prepare the output, then the run loop with its frames, exports and report. Long because
// it is the one place where every output of a run is wired together; each output is a class above.
int run_command(const RunOptions& opt) {
  // bad input: exit 2
  std::unique_ptr<Simulation> sim;
  try {
    LoadedScene loaded = load_scene(opt.scene, opt.limits);
    if (opt.steps) loaded.scene.sim.steps = *opt.steps;
    if (opt.every) loaded.scene.render.every = *opt.every;
    if (opt.strict) loaded.scene.sim.strict = true;
    sim = std::make_unique<Simulation>(std::move(loaded));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taut: %s\n", e.what());
    return 2;
  }
  const std::string& ext = opt.export_format;
  if (!ext.empty() && ext != "obj" && ext != "ply") {
    std::fprintf(stderr, "taut: --export: expected obj or ply, got '%s'\n", ext.c_str());
    return 2;
  }
  const Scene& scene = sim->scene();
  const Model& model = sim->model();
  const State& state = sim->state();
  const bool frames = opt.frames && scene.render.enabled;
  const bool frames_to_disk = frames && !opt.on_frame;
  if (const std::string why = prepare_output(opt, frames_to_disk); !why.empty()) {
    std::fprintf(stderr, "taut: %s\n", why.c_str());
    return 2;
  }
  const fs::path out(opt.out), report_path = out / "report.json";
  FrameWriter images(opt, out / "frames");
  MeshExporter meshes(ext, out / "meshes");

  nlohmann::json report = {{"scene", scene.name},
                           {"scene_file", scene.path},
                           {"dt", model.dt},
                           {"vertices", model.num_vertices()},
                           {"triangles", model.tris.size()},
                           {"tetrahedra", model.tets.size()},
                           {"stages", sim->stage_names()},
                           // defaults that change what a step does where it would not hold
                           {"substeps",
                            {{"enabled", model.substeps.enabled},
                             {"max", model.substeps.max},
                             {"obstacle_travel", model.substeps.obstacle_travel},
                             {"budget_s", model.substeps.budget_s}}},
                           {"strict", model.strict}};
  nlohmann::json steps = nlohmann::json::array();
  RunSummary totals;
  nlohmann::json contact;  // the contact sheet's summary, once written
  auto finish = [&](const std::string& status, const std::string& error) {
    nlohmann::json summary = {
        {"status", status}, {"steps", int(steps.size())}, {"simulated_s", state.t}, {"frames", images.count()}};
    if (meshes.enabled()) summary["meshes_exported"] = meshes.count();
    if (!contact.is_null()) summary["contact_sheet"] = contact;
    if (!error.empty()) summary["error"] = error;
    totals.write(summary);
    images.summarise(summary);
    report["steps"] = steps;
    report["summary"] = summary;
    write_json(report_path.string(), report);
  };
  // a failure during the run: exit 1 (2 for the scene's own script), the report written as far as it got
  auto fail = [&](const std::string& where, const std::string& msg, int status) {
    std::fprintf(stderr, "taut: %s%s\n", where.c_str(), msg.c_str());
    try {
      finish("failed", msg);
    } catch (...) {
    }
    return status;
  };

  try {
    if (frames) images.open(scene, model);  // the only place a GL context is made
    OverlayStats ov;
    measure_state(model, sim->state(), ov.strain);
    if (frames) images.write(scene, model, state, ov);
    meshes.write(model, state);
    Progress progress(scene.name, scene.sim.steps, !opt.quiet);
    const Stopwatch clock;
    bool warned_cap = false;
    sim->run(scene.sim.steps, [&](const StepReport& r) {
      if (!r.verdict.held()) warn_degraded(r);
      if (r.newton.capped && !warned_cap) {
        warned_cap = true;
        warn_newton_cap(r, model);
      }
      nlohmann::json sj = step_json(r);
      ov.strain = r.strain;
      ov.newton_iterations = r.newton.iterations;
      ov.limiting = r.limiting;
      ov.limiting_status = limiting_status(r);
      ov.collisions = r.collisions;
      if (opt.overlay_wall_times) ov.wall = r.wall;
      const bool frame_step = state.step % scene.render.every == 0;
      if (frames && frame_step) {
        images.write(scene, model, state, ov);
        sj["wall_s"]["render"] = images.last_render_s();
        sj["wall_s"]["write"] = images.last_write_s();
      }
      if (frame_step) meshes.write(model, state);
      steps.push_back(std::move(sj));
      totals.add(r);  // with steps[]: a step whose frame failed is in neither
      progress.update(state.step, clock.seconds());
    });
    contact = images.write_contact_sheet(out);
    finish(totals.degraded() > 0 ? "degraded" : "ok", "");
  } catch (const SceneError& e) {
    return fail("", e.what(), 2);
  } catch (const StepError& e) {
    return fail(opt.scene + ": ", e.what(), 1);
  } catch (const OutputError& e) {
    return fail("", "step " + std::to_string(state.step) + ", stage " + e.stage + ": " + e.what(), 1);
  } catch (const RenderError& e) {
    return fail("", "step " + std::to_string(state.step) + ", stage render: " + e.what(), 1);
  } catch (const std::exception& e) {
    return fail("", "step " + std::to_string(state.step) + ": " + e.what(), 1);
  }

  if (totals.degraded() > 0)
    std::fprintf(stderr, "taut: %s: %d of %d steps broke a guarantee (summary.verdicts in %s)\n", opt.scene.c_str(),
                 totals.degraded(), totals.steps(), report_path.string().c_str());
  if (!opt.quiet) {
    std::printf("%s: %d steps, %.3f s simulated\n", scene.name.c_str(), int(steps.size()), state.t);
    std::printf("report: %s\n", report_path.string().c_str());
    const int nf = images.count();
    if (nf > 0 && frames_to_disk)
      std::printf("frames: %s/0000.png .. %04d.png (%d)\n", (out / "frames").string().c_str(), nf - 1, nf);
    if (meshes.count() > 0)
      std::printf("meshes: %s/0000.%s .. %04d.%s (%d)\n", (out / "meshes").string().c_str(), ext.c_str(),
                  meshes.count() - 1, ext.c_str(), meshes.count());
  }
  return totals.degraded() > 0 ? 3 : 0;
}

}  // namespace taut
