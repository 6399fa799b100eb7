#include "app/run.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "app/frame.hpp"
#include "app/report.hpp"
#include "engine/mesh/export.hpp"
#include "engine/step/step.hpp"
#include "render/headless.hpp"
#include "render/renderer.hpp"
#include "scripting/scene.hpp"

namespace fs = std::filesystem;

namespace taut {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Frames left by an earlier run in the same directory would mix with this run's.
void remove_stale_frames(const fs::path& dir, const std::regex& frame = std::regex(R"(\d{4,}\.png(\.part)?)")) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file(ec) && std::regex_match(e.path().filename().string(), frame)) fs::remove(e.path(), ec);
}

class Progress {
 public:
  Progress(int total, bool enabled) : total_(total), enabled_(enabled && isatty(STDERR_FILENO)) {}
  void update(int done, double mean_step_s) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total_ && std::chrono::duration<double>(now - last_).count() < 0.2) return;
    last_ = now;
    std::fprintf(stderr, "\rstep %d/%d  %.1f ms/step  %.0f s left   ", done, total_, 1e3 * mean_step_s,
                 mean_step_s * (total_ - done));
    if (done == total_) std::fprintf(stderr, "\n");
  }

 private:
  int total_;
  bool enabled_;
  std::chrono::steady_clock::time_point last_{};
};

struct ExportError : std::runtime_error {
  using std::runtime_error::runtime_error;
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

}  // namespace

int run_command(const RunOptions& opt) {
  // bad input: exit 2
  LoadedScene loaded;
  try {
    loaded = load_scene(opt.scene, opt.limits);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taut: %s\n", e.what());
    return 2;
  }
  Scene& scene = loaded.scene;
  if (opt.steps) scene.sim.steps = *opt.steps;
  if (opt.every) scene.render.every = *opt.every;
  const bool frames = opt.frames && scene.render.enabled;
  const bool frames_to_disk = frames && !opt.on_frame;

  const std::string& ext = opt.export_format;
  if (!ext.empty() && ext != "obj" && ext != "ply") {
    std::fprintf(stderr, "taut: --export: expected obj or ply, got '%s'\n", ext.c_str());
    return 2;
  }
  const MeshFormat format = ext == "ply" ? MeshFormat::Ply : MeshFormat::Obj;

  const fs::path out(opt.out), frames_dir = out / "frames", meshes_dir = out / "meshes";
  std::error_code ec;
  fs::create_directories(frames_to_disk ? frames_dir : out, ec);
  if (!ec && !ext.empty()) fs::create_directories(meshes_dir, ec);
  if (ec || !fs::is_directory(out)) {
    std::fprintf(stderr, "taut: --out %s: cannot create directory: %s\n", opt.out.c_str(), ec.message().c_str());
    return 2;
  }
  if (frames_to_disk) remove_stale_frames(frames_dir);
  if (!ext.empty()) remove_stale_frames(meshes_dir, std::regex(R"(\d{4,}\.(obj|ply)(\.part)?)"));

  const Model model = build_model(scene.sim);
  State state = initial_state(model);
  Stepper stepper(model);

  nlohmann::json report = {{"scene", scene.name},
                           {"scene_file", scene.path},
                           {"dt", model.dt},
                           {"vertices", model.num_vertices()},
                           {"triangles", model.tris.size()},
                           {"tetrahedra", model.tets.size()},
                           {"stages", stepper.stage_names()}};
  nlohmann::json steps = nlohmann::json::array();
  const fs::path report_path = out / "report.json";

  std::unique_ptr<HeadlessContext> gl;
  std::unique_ptr<Renderer> renderer;
  FrameSpec spec;
  int frame_count = 0, export_count = 0;
  std::vector<double> render_s, write_s, step_s;
  std::vector<std::vector<StageTime>> stage_s;

  nlohmann::json contact;  // the contact sheet's summary, once written
  auto finish = [&](const std::string& status, const std::string& error) {
    nlohmann::json summary = {
        {"status", status}, {"steps", int(steps.size())}, {"simulated_s", state.t}, {"frames", frame_count}};
    if (!ext.empty()) summary["meshes_exported"] = export_count;
    if (!contact.is_null()) summary["contact_sheet"] = contact;
    if (!error.empty()) summary["error"] = error;
    if (!step_s.empty()) {
      double sum = 0;
      for (double s : step_s) sum += s;
      nlohmann::json per_stage = nlohmann::json::object();
      for (size_t k = 0; k < stage_s.front().size(); ++k) {
        std::vector<double> v;
        for (const auto& st : stage_s) v.push_back(st[k].seconds);
        per_stage[stage_s.front()[k].name] = median(v);
      }
      summary["wall_s"] = {{"steps_total", sum},
                           {"step_mean", sum / step_s.size()},
                           {"step_median", median(step_s)},
                           {"stage_median", per_stage}};
      double max_sigma = -1e300, min_sigma = 1e300;
      int max_flipped = 0, newton_total = 0, capped = 0;
      std::optional<double> violation;
      for (const auto& s : steps) {
        max_sigma =
            std::max(max_sigma, s["strain"]["max_sigma"].is_number() ? s["strain"]["max_sigma"].get<double>() : 0);
        min_sigma =
            std::min(min_sigma, s["strain"]["min_sigma"].is_number() ? s["strain"]["min_sigma"].get<double>() : 0);
        max_flipped = std::max(max_flipped, s["strain"]["flipped"].get<int>());
        newton_total += s["newton"]["iterations"].get<int>();
        capped += s["newton"]["capped"].get<bool>();
        if (s["strain"]["max_violation"].is_number())
          violation = std::max(violation.value_or(0), s["strain"]["max_violation"].get<double>());
      }
      summary["strain"] = {{"max_sigma", max_sigma},
                           {"min_sigma", min_sigma},
                           {"max_flipped", max_flipped},
                           {"max_violation", violation ? nlohmann::json(*violation) : nlohmann::json(nullptr)}};
      summary["newton_iterations_mean"] = double(newton_total) / steps.size();
      summary["newton_capped_steps"] = capped;
      if (steps.front().contains("strain_limiting")) {
        long its = 0, rounds = 0;
        int not_optimal = 0;
        for (const auto& s : steps) {
          its += s["strain_limiting"]["iterations"].get<int>();
          rounds += s["strain_limiting"]["rounds"].get<int>();
          not_optimal += s["strain_limiting"]["status"] != "optimal";
        }
        summary["strain_limiting"] = {{"solver", steps.front()["strain_limiting"]["solver"]},
                                      {"iterations_mean", double(its) / steps.size()},
                                      {"rounds_mean", double(rounds) / steps.size()},
                                      {"steps_not_optimal", not_optimal}};
      }
    }
    if (frame_count > 0) summary["frame_s"] = {{"render_median", median(render_s)}, {"write_median", median(write_s)}};
    if (gl) summary["renderer"] = gl->description();
    report["steps"] = steps;
    report["summary"] = summary;
    write_json(report_path.string(), report);
  };

  try {
    if (frames) {
      // the only place a GL context is made: a run without images never opens one
      gl = HeadlessContext::create();
      renderer = std::make_unique<Renderer>();
      spec = frame_spec(scene, model);
    }
    OverlayStats ov;
    std::vector<Image> thumbs;  // contact sheet: every frame at about 320 pixels wide
    auto render_frame = [&](double& render_time) {
      const auto t0 = std::chrono::steady_clock::now();
      ov.frame = frame_count;
      ov.step = state.step;
      ov.t = state.t;
      const Overlay overlay = make_overlay(scene, ov);
      const Image img =
          renderer->render(draw_meshes(model, state, stepper), spec, scene.render.overlay ? &overlay : nullptr);
      render_time = seconds_since(t0);
      const auto t1 = std::chrono::steady_clock::now();
      if (opt.on_frame) {
        opt.on_frame(frame_count, img);
      } else {
        char name[32];
        std::snprintf(name, sizeof name, "%04d.png", frame_count);
        write_png((frames_dir / name).string(), img);
      }
      write_s.push_back(seconds_since(t1));
      render_s.push_back(render_time);
      if (opt.contact_sheet) thumbs.push_back(downscale(img, std::max(1, (img.width + 319) / 320)));
      ++frame_count;
    };

    // on the frame schedule, with or without images
    auto export_frame = [&] {
      if (ext.empty()) return;
      char name[32];
      std::snprintf(name, sizeof name, "%04d.%s", export_count, ext.c_str());
      try {
        write_meshes((meshes_dir / name).string(), export_meshes(model, state), format);
      } catch (const std::runtime_error& e) {
        throw ExportError(e.what());
      }
      ++export_count;
    };

    stepper.measure(model, state, ov.strain);
    if (frames) {
      double t;
      render_frame(t);
    }
    export_frame();
    Progress progress(scene.sim.steps, !opt.quiet);
    bool warned_cap = false;
    for (int i = 0; i < scene.sim.steps; ++i) {
      if (loaded.script->has_on_step()) {
        try {
          loaded.script->on_step(state.t + model.dt, i).apply(model, state);
        } catch (const SceneError& e) {
          std::fprintf(stderr, "taut: %s\n", e.what());
          try {
            finish("failed", e.what());
          } catch (...) {
          }
          return 2;
        }
      }
      StepReport r = stepper.step(model, state);
      if (r.newton.capped && !warned_cap) {
        warned_cap = true;
        std::fprintf(stderr,
                     "taut: warning: step %d: Newton stopped at newton.max_iterations = %d (last update %.3g m/s, "
                     "tolerance %.3g m/s); the step is kept, see newton.capped in the report\n",
                     r.step, model.newton.max_iterations, r.newton.update, model.newton.tolerance);
      }
      step_s.push_back(r.total);
      stage_s.push_back(r.wall);
      nlohmann::json sj = step_json(r);
      ov.strain = r.strain;
      ov.newton_iterations = r.newton.iterations;
      ov.limiting = r.limiting;
      ov.collisions = r.collisions;
      if (opt.overlay_wall_times) ov.wall = r.wall;
      if (frames && (i + 1) % scene.render.every == 0) {
        double t;
        render_frame(t);
        sj["wall_s"]["render"] = t;
        sj["wall_s"]["write"] = write_s.back();
      }
      if ((i + 1) % scene.render.every == 0) export_frame();
      steps.push_back(std::move(sj));
      double mean = 0;
      for (double s : step_s) mean += s;
      progress.update(i + 1, mean / step_s.size());
    }
    if (opt.contact_sheet && !thumbs.empty()) {
      // at most 64 tiles, evenly spaced over the run with the first and last frames, said in the report
      const int n = int(thumbs.size()), shown = std::min(n, 64);
      std::vector<Image> tiles;
      nlohmann::json which = nlohmann::json::array();
      for (int k = 0; k < shown; ++k) {
        const int f = shown == 1 ? 0 : int(std::lround(double(k) * (n - 1) / (shown - 1)));
        tiles.push_back(std::move(thumbs[f]));
        which.push_back(f);
      }
      const int columns = int(std::ceil(std::sqrt(double(shown))));
      write_png((out / "contact_sheet.png").string(), tile_images(tiles, columns));
      contact = {{"file", "contact_sheet.png"}, {"columns", columns}, {"frames", which}};
    }
    finish("ok", "");
  } catch (const StepError& e) {
    std::fprintf(stderr, "taut: %s: %s\n", opt.scene.c_str(), e.what());
    try {
      finish("failed", e.what());
    } catch (...) {
    }
    return 1;
  } catch (const ExportError& e) {
    const std::string msg = "step " + std::to_string(state.step) + ", stage export: " + e.what();
    std::fprintf(stderr, "taut: %s\n", msg.c_str());
    try {
      finish("failed", msg);
    } catch (...) {
    }
    return 1;
  } catch (const RenderError& e) {
    const std::string msg = "step " + std::to_string(state.step) + ", stage render: " + e.what();
    std::fprintf(stderr, "taut: %s\n", msg.c_str());
    try {
      finish("failed", msg);
    } catch (...) {
    }
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taut: step %d: %s\n", state.step, e.what());
    return 1;
  }

  if (!opt.quiet) {
    std::printf("%s: %d steps, %.3f s simulated\n", scene.name.c_str(), int(steps.size()), state.t);
    std::printf("report: %s\n", report_path.string().c_str());
    if (frame_count > 0 && frames_to_disk)
      std::printf("frames: %s/0000.png .. %04d.png (%d)\n", frames_dir.string().c_str(), frame_count - 1, frame_count);
    if (export_count > 0)
      std::printf("meshes: %s/0000.%s .. %04d.%s (%d)\n", meshes_dir.string().c_str(), ext.c_str(), export_count - 1,
                  ext.c_str(), export_count);
  }
  return 0;
}

}  // namespace taut
