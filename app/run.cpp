#include "app/run.hpp"

#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "app/checkpoint.hpp"
#include "app/frame.hpp"
#include "app/provenance.hpp"
#include "app/report.hpp"
#include "app/simulation.hpp"
#include "app/util.hpp"
#include "engine/mesh/export.hpp"
#include "engine/step/state_io.hpp"
#include "engine/stop.hpp"
#include "render/headless.hpp"
#include "render/renderer.hpp"

namespace fs = std::filesystem;

namespace taut {

namespace {

// What each material is made of, with the preset it started from: a user reading the report sees
// the numbers a preset gave.
nlohmann::json materials_json(const Model& model) {
  nlohmann::json out = nlohmann::json::array();
  for (const MaterialDef& m : model.materials) {
    nlohmann::json j = {{"name", m.name}, {"kind", m.kind == MaterialKind::Cloth ? "cloth" : "solid"}};
    if (!m.preset.empty()) j["preset"] = m.preset;
    if (m.kind == MaterialKind::Cloth)
      j.update({{"density", m.cloth.density},
                {"stretch", m.cloth.stretch},
                {"shear", m.cloth.shear},
                {"bend", m.cloth.bend}});
    else
      j.update({{"density", m.solid.density}, {"young", m.solid.young}, {"poisson", m.solid.poisson}});
    out.push_back(j);
  }
  return out;
}

}  // namespace

namespace {

// The contact sheet holds at most this many tiles, each about this many pixels wide.
constexpr int kSheetTiles = 64;
constexpr int kTileWidth = 320;

// Frames left by an earlier run in the same directory would mix with this run's: those numbered
// `from` and up go (a resumed run keeps the frames before its checkpoint). `name`'s first group
// is the number.
void remove_stale_files(const fs::path& dir, const std::regex& name, int from) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::smatch m;
    const std::string file = e.path().filename().string();
    if (e.is_regular_file(ec) && std::regex_match(file, m, name) && std::stol(m[1]) >= from) fs::remove(e.path(), ec);
  }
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
    const std::vector<DrawMesh> meshes = draw_meshes(model, state, scene.render.scalar, ov.collisions.contact_vertices);
    FrameSpec spec = spec_;
    fit_scalar_range(spec, scene.render, meshes);
    const Image img = renderer_->render(meshes, spec, scene.render.overlay ? &overlay : nullptr);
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
    steps_.push_back(state.step);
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
      Image tile = std::move(thumbs_[f]);
      draw_label(tile, 4, 4, "step " + std::to_string(steps_[size_t(f)]));  // which moment each tile is
      tiles.push_back(std::move(tile));
      which.push_back(f);
    }
    const int columns = int(std::ceil(std::sqrt(double(shown))));
    write_png((out / "contact_sheet.png").string(), tile_images(tiles, columns));
    return {{"file", "contact_sheet.png"}, {"columns", columns}, {"frames", which}};
  }
  int count() const { return count_; }
  // the step of the last frame written; -1 before any
  int last_step() const { return steps_.empty() ? -1 : steps_.back(); }
  nlohmann::json save() const {
    return {{"count", count_}, {"steps", steps_}, {"render_s", render_s_}, {"write_s", write_s_}};
  }
  // A resumed run's frames so far (their thumbnails read back from DIR/frames); throws RenderError.
  void restore(const nlohmann::json& j) {
    count_ = j.at("count").get<int>();
    j.at("steps").get_to(steps_);
    j.at("render_s").get_to(render_s_);
    j.at("write_s").get_to(write_s_);
    if (!opt_.contact_sheet) return;
    for (int f = 0; f < count_; ++f) {
      char name[32];
      std::snprintf(name, sizeof name, "%04d.png", f);
      const Image img = read_png((dir_ / name).string());
      thumbs_.push_back(downscale(img, std::max(1, (img.width + kTileWidth - 1) / kTileWidth)));
    }
  }
  double last_render_s() const { return render_s_.back(); }
  double last_write_s() const { return write_s_.back(); }
  void summarise(nlohmann::json& summary) const {
    if (count_ > 0) summary["frame_s"] = {{"render_median", median(render_s_)}, {"write_median", median(write_s_)}};
    summary["frame_steps"] = steps_;
    if (gl_) summary["renderer"] = gl_->description();
  }
  std::string renderer() const { return gl_ ? gl_->description() : std::string(); }

 private:
  const RunOptions& opt_;
  fs::path dir_;
  std::unique_ptr<HeadlessContext> gl_;
  std::unique_ptr<Renderer> renderer_;
  FrameSpec spec_;
  int count_ = 0;
  std::vector<int> steps_;  // the step each frame shows
  std::vector<double> render_s_, write_s_;
  std::vector<Image> thumbs_;
};

// A mesh's name as a file name: letters, digits, '-', '_' and '.' kept, anything else '_'.
std::string file_stem(const std::string& name) {
  std::string s = name.empty() ? "mesh" : name;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  return s;
}

// Every simulated vertex and element as a VTK grid: triangles and tetrahedra with their strain
// (the singular values the last step measured, the violation of their material's limits, flipped)
// and mesh index; points with velocity, mesh index and pinned.
VtuGrid vtu_grid(const Model& model, const State& state) {
  VtuGrid g;
  g.points = state.x;
  std::vector<double> mesh_of(size_t(model.num_vertices()), 0), pinned(size_t(model.num_vertices()), 0);
  for (size_t m = 0; m < model.meshes.size(); ++m)
    for (int i = 0; i < model.meshes[m].num_vertices; ++i)
      mesh_of[size_t(model.meshes[m].first_vertex + i)] = double(m);
  for (int v = 0; v < model.num_vertices(); ++v) pinned[size_t(v)] = model.pinned[size_t(v)] ? 1 : 0;
  VtuGrid::Array vel{"velocity", 3, false, {}};
  vel.value.assign(size_t(state.v.size()), 0.0);
  for (int v = 0; v < model.num_vertices(); ++v)
    for (int c = 0; c < 3; ++c) vel.value[size_t(3 * v + c)] = state.v(v, c);
  g.point_data = {vel, {"mesh", 1, true, mesh_of}, {"pinned", 1, true, pinned}};
  VtuGrid::Array smax{"sigma_max", 1, false, {}}, smin{"sigma_min", 1, false, {}}, viol{"violation", 1, false, {}},
      flip{"flipped", 1, true, {}}, mesh{"mesh", 1, true, {}};
  auto add = [&](const std::vector<int>& v, std::uint8_t type, const ElementStrain* e, int material) {
    g.cells.push_back(v);
    g.types.push_back(type);
    const double hi = e ? e->sigma_max : 1.0, lo = e ? e->sigma_min : 1.0;
    smax.value.push_back(hi);
    smin.value.push_back(lo);
    viol.value.push_back(e ? limit_violation(model.materials[size_t(material)], *e) : 0.0);
    flip.value.push_back(e && e->flipped ? 1 : 0);
    mesh.value.push_back(mesh_of[size_t(v[0])]);
  };
  for (size_t t = 0; t < model.tris.size(); ++t) {
    const TriElement& el = model.tris[t];
    add({el.v[0], el.v[1], el.v[2]}, kVtkTriangle, t < state.tri_strain.size() ? &state.tri_strain[t] : nullptr,
        el.material);
  }
  for (size_t t = 0; t < model.tets.size(); ++t) {
    const TetElement& el = model.tets[t];
    add({el.v[0], el.v[1], el.v[2], el.v[3]}, kVtkTetra, t < state.tet_strain.size() ? &state.tet_strain[t] : nullptr,
        el.material);
  }
  g.cell_data = {smax, smin, viol, flip, mesh};
  return g;
}

// --export: the simulated meshes at each frame, with or without images: OBJ or PLY surfaces
// (NNNN.EXT), a VTK series (NNNN.vtu and series.pvd) or, per mesh, its rest surface as NAME.obj and
// a PC2 point cache NAME.pc2 of its surface vertices.
class MeshExporter {
 public:
  MeshExporter(std::string format, const fs::path& dir) : format_(std::move(format)), dir_(dir) {}
  bool enabled() const { return !format_.empty(); }
  void write(const Model& model, const State& state) {
    if (!enabled()) return;
    char name[32];
    std::snprintf(name, sizeof name, "%04d.%s", count_, format_ == "vtk" ? "vtu" : format_.c_str());
    try {
      if (format_ == "vtk") {
        write_vtu((dir_ / name).string(), vtu_grid(model, state));
        times_.push_back(report_time(state.t));
        std::vector<std::pair<double, std::string>> series;
        for (int f = 0; f < int(times_.size()); ++f) {
          std::snprintf(name, sizeof name, "%04d.vtu", f);
          series.emplace_back(times_[size_t(f)], name);
        }
        write_pvd((dir_ / "series.pvd").string(), series);
      } else if (format_ == "pc2") {
        const std::vector<ExportMesh> now = export_meshes(model, state);
        if (count_ == 0) {
          State rest = state;
          rest.x = model.X;
          const std::vector<ExportMesh> at_rest = export_meshes(model, rest);
          for (size_t m = 0; m < now.size(); ++m) {
            write_meshes(cache_path(now, m, ".obj"), {at_rest[m]}, MeshFormat::Obj);
            pc2_create(cache_path(now, m, ".pc2"), int(now[m].x.rows()));
          }
        }
        for (size_t m = 0; m < now.size(); ++m) pc2_append(cache_path(now, m, ".pc2"), now[m].x);
      } else {
        write_meshes((dir_ / name).string(), export_meshes(model, state),
                     format_ == "ply" ? MeshFormat::Ply : MeshFormat::Obj);
      }
    } catch (const std::runtime_error& e) {
      throw OutputError("export", e.what());
    }
    ++count_;
    last_step_ = state.step;
  }
  int count() const { return count_; }
  int last_step() const { return last_step_; }
  nlohmann::json save() const { return {{"count", count_}, {"last_step", last_step_}, {"times", times_}}; }
  // a resumed run: the series and caches as they were at the checkpoint
  void restore(const nlohmann::json& j, const Model& model, const State& state) {
    count_ = j.at("count").get<int>();
    last_step_ = j.at("last_step").get<int>();
    times_ = j.value("times", std::vector<double>{});
    if (format_ == "pc2" && count_ > 0) {
      const std::vector<ExportMesh> now = export_meshes(model, state);
      for (size_t m = 0; m < now.size(); ++m) pc2_truncate(cache_path(now, m, ".pc2"), count_);
    }
  }

 private:
  std::string cache_path(const std::vector<ExportMesh>& meshes, size_t m, const char* ext) const {
    std::string stem = file_stem(meshes[m].name);
    for (size_t k = 0; k < m; ++k)  // two names that map to one stem get the mesh's index too
      if (file_stem(meshes[k].name) == stem) {
        stem += "_" + std::to_string(m);
        break;
      }
    return (dir_ / (stem + ext)).string();
  }

  std::string format_;
  fs::path dir_;
  int count_ = 0;
  int last_step_ = -1;
  std::vector<double> times_;  // vtk: each frame's t
};

// Creates OUT (and its frames/ and meshes/ as the run needs them) and clears what an earlier run
// left there from frame `keep_frames` and mesh file `keep_meshes` on; an empty string, or why not.
std::string prepare_output(const RunOptions& opt, bool frames_to_disk, int keep_frames, int keep_meshes) {
  const fs::path out(opt.out);
  std::error_code ec;
  fs::create_directories(frames_to_disk ? out / "frames" : out, ec);
  if (!ec && !opt.export_format.empty()) fs::create_directories(out / "meshes", ec);
  if (ec || !fs::is_directory(out)) return "--out " + opt.out + ": cannot create directory: " + ec.message();
  if (::access(out.c_str(), W_OK) != 0) return "--out " + opt.out + ": cannot write there: " + std::strerror(errno);
  if (frames_to_disk) remove_stale_files(out / "frames", std::regex(R"((\d{4,})\.png(\.part)?)"), keep_frames);
  if (!opt.export_format.empty())
    remove_stale_files(out / "meshes", std::regex(R"((\d{4,})\.(obj|ply|vtu)(\.part)?)"), keep_meshes);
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

// The signal that asked the run to stop (0: none). A second one ends the process at once, as if
// nothing had caught the first.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void on_stop_signal(int sig) {
  if (g_stop_signal != 0) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  g_stop_signal = sig;
  request_stop();
}

// SIGINT and SIGTERM ask the run to stop (the step in progress gives way, engine/stop.hpp) for the
// run's lifetime. SIGXFSZ is ignored, so that a file-size limit fails a write (one clear line)
// instead of killing the process.
class StopSignals {
 public:
  StopSignals() {
    g_stop_signal = 0;
    clear_stop();
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;
    sigemptyset(&ignore.sa_mask);
    sigaction(SIGXFSZ, &ignore, &old_xfsz_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
    sigaction(SIGXFSZ, &old_xfsz_, nullptr);
    clear_stop();
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  int signal() const { return g_stop_signal; }
  static const char* name(int sig) { return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal"; }

 private:
  struct sigaction old_int_ {
  }, old_term_{}, old_xfsz_{};
};

// Rest positions, dt and element counts: a checkpoint of another model is refused even when the
// scene's text is the same (a mesh file it reads changed).
std::string model_hash(const Model& m) {
  std::string b(reinterpret_cast<const char*>(m.X.data()), sizeof(double) * size_t(m.X.size()));
  b.append(reinterpret_cast<const char*>(&m.dt), sizeof m.dt);
  b += "," + std::to_string(m.tris.size()) + "," + std::to_string(m.tets.size());
  return bytes_hash(b);
}

// report.json is rewritten during a run at most this often (s), and never more than a twentieth of
// the time: a run killed by anything it cannot catch keeps its figures up to a few seconds before.
constexpr double kReportInterval = 5.0;
// The end of step k (counted from 1) without the float noise of adding dt k times.
double step_time(const Model& model, int k) { return report_time(k * model.dt); }
constexpr double kReportShare = 20.0;

}  // namespace

// Load, resume, prepare the output, then the run loop with its frames, exports, checkpoints and
// report. Long because it is the one place where every output of a run is wired together, with
// each way a run can end (done, failed, interrupted); each output is a class above.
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
  if (!ext.empty() && ext != "obj" && ext != "ply" && ext != "vtk" && ext != "pc2") {
    std::fprintf(stderr, "taut: --export: expected obj, ply, vtk or pc2, got '%s'\n", ext.c_str());
    return 2;
  }
  const Scene& scene = sim->scene();
  const Model& model = sim->model();
  State& state = sim->state();
  const bool frames = opt.frames && scene.render.enabled;
  const bool frames_to_disk = frames && !opt.on_frame;
  const fs::path out(opt.out), report_path = out / "report.json", checkpoint_dir = out / "checkpoints";
  FrameWriter images(opt, out / "frames");
  MeshExporter meshes(ext, out / "meshes");
  // what fixes the outputs' schedule: a resumed run must keep it
  const nlohmann::json schedule = {{"every", scene.render.every},
                                   {"frames", frames},
                                   {"export", ext},
                                   {"contact_sheet", opt.contact_sheet},
                                   {"strict", model.strict},
                                   {"overlay", scene.render.overlay},
                                   {"width", scene.render.width},
                                   {"height", scene.render.height}};
  nlohmann::json steps = nlohmann::json::array(), resumes = nlohmann::json::array();
  RunSummary totals;
  bool warned_cap = false;

  // --resume: the newest checkpoint, checked against this scene, model and schedule (exit 2)
  int frames_kept = 0, meshes_kept = 0;
  if (opt.resume) {
    const std::optional<fs::path> file = latest_checkpoint(checkpoint_dir);
    auto refuse = [&](const std::string& why) {
      std::fprintf(stderr, "taut: --resume: %s\n", why.c_str());
      return 2;
    };
    if (!file)
      return refuse("no checkpoint in " + checkpoint_dir.string() +
                    " (a run writes them with --checkpoint-every N, and when SIGINT or SIGTERM stops it)");
    try {
      const RunCheckpoint c = read_checkpoint(*file);
      if (c.scene_hash != file_hash(opt.scene))
        return refuse(file->string() + " was written for another text of " + opt.scene +
                      " (it changed since); run it afresh without --resume");
      if (c.model_hash != model_hash(model))
        return refuse(file->string() + " was written for another model of " + opt.scene +
                      " (a mesh file it reads changed?); run it afresh without --resume");
      for (const auto& [key, value] : schedule.items())
        if (c.options.value(key, nlohmann::json()) != value)
          return refuse(file->string() + " was written with " + key + " = " +
                        c.options.value(key, nlohmann::json()).dump() + ", this run has " + value.dump() +
                        " (frames and exports would not line up)");
      state = load_state(c.state, model);
      steps = c.run.at("steps");
      totals = RunSummary::restore(c.run.at("totals"));
      warned_cap = c.run.at("warned_cap").get<bool>();
      meshes.restore(c.run.at("meshes"), model, state);
      resumes = c.run.at("resumes");
      images.restore(c.run.at("frames"));
      frames_kept = images.count();
      meshes_kept = meshes.count();
      resumes.push_back({{"from_step", c.step}, {"checkpoint", file->filename().string()}});
    } catch (const std::exception& e) {  // read_checkpoint's (naming the file), StateFormatError, RenderError, json's
      const std::string what = e.what();
      return refuse(what.rfind(file->string(), 0) == 0 ? what : file->string() + ": " + what);
    }
  }
  if (const std::string why = prepare_output(opt, frames_to_disk, frames_kept, meshes_kept); !why.empty()) {
    std::fprintf(stderr, "taut: %s\n", why.c_str());
    return 2;
  }

  nlohmann::json report = {{"provenance", provenance()},
                           {"scene", scene.name},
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
                           {"strict", model.strict},
                           {"newton",
                            {{"max_iterations", model.newton.max_iterations},
                             {"tolerance", model.newton.tolerance},
                             {"decrease_tolerance", model.newton.decrease_tolerance},
                             {"exact_hessian", model.newton.exact_hessian},
                             {"reuse_factor", model.newton.reuse_factor},
                             {"extrapolate", model.newton.extrapolate}}},
                           {"materials", materials_json(model)},
                           {"notes", model.notes}};
  for (const std::string& n : model.notes) std::fprintf(stderr, "taut: note: %s\n", n.c_str());
  if (!resumes.empty()) report["resumed"] = resumes;
  nlohmann::json contact;  // the contact sheet's summary, once written
  std::string checkpoint_file;
  const int completed_at_start = state.step;
  // report.json as the run stands; throws std::runtime_error when it cannot be written
  auto write_report = [&](const std::string& status, const std::string& error) {
    nlohmann::json summary = {{"status", status},
                              {"steps", totals.steps()},
                              {"simulated_s", report_time(state.t)},
                              {"frames", images.count()}};
    if (meshes.enabled()) summary["meshes_exported"] = meshes.count();
    if (!contact.is_null()) summary["contact_sheet"] = contact;
    if (!checkpoint_file.empty()) summary["checkpoint"] = checkpoint_file;
    if (!error.empty()) summary["error"] = error;
    totals.write(summary);
    images.summarise(summary);
    // the GL context is made at the first frame
    if (const std::string gl = images.renderer(); !gl.empty()) report["provenance"]["renderer"] = gl;
    report["steps"] = steps;
    report["summary"] = summary;
    write_json(report_path.string(), report);
  };
  auto save_checkpoint = [&](const State& s) {
    RunCheckpoint c;
    c.step = s.step;
    c.scene_hash = file_hash(opt.scene);
    c.model_hash = model_hash(model);
    c.options = schedule;
    c.state = save_state(s);
    c.run = {{"steps", steps},          {"totals", totals.save()}, {"warned_cap", warned_cap},
             {"frames", images.save()}, {"meshes", meshes.save()}, {"resumes", resumes}};
    checkpoint_file = fs::relative(write_checkpoint(checkpoint_dir, c), out).string();
  };
  // The last state rendered and exported, when the frame schedule left it out (a run of 10
  // steps at every = 4 ends with a frame of step 10); nothing for a state that is not finite.
  OverlayStats ov;
  auto show_last = [&](const State& s) {
    if (!s.x.allFinite()) return false;
    if (frames && images.last_step() != s.step) images.write(scene, model, s, ov);
    if (meshes.enabled() && meshes.last_step() != s.step) meshes.write(model, s);
    return true;
  };
  // A failure during the run: exit 1. The report gets the failing step (its stage and error, and
  // its state's strain as far as it got) and, with frames or export on, so does the output.
  // `kind`: the step failed in its script callback (the state is as the last step left it), in a
  // stage (the state is as far as the step got), or one of the outputs of a completed step failed.
  enum class Failed { OnStep, Stage, Output };
  auto fail = [&](int step, const std::string& stage, const std::string& msg, Failed kind) {
    const std::string line = "step " + std::to_string(step) + ", stage " + stage + ": " + msg;
    std::fprintf(stderr, "taut: %s\n", line.c_str());
    const bool advanced = kind == Failed::Stage;
    nlohmann::json entry = {{"step", step},   {"t", step_time(model, step + 1)},
                            {"failed", true}, {"stage", stage},
                            {"error", msg},   {"verdict", {{"held", false}, {"failed", stage}}}};
    std::string shown;
    try {
      if (!advanced) {  // the last completed state, shown as the run's end
        show_last(state);
      } else {  // the state the step left, measured against its own normals
        StrainStats stats;
        measure_state(model, state, stats);
        entry["strain"] = strain_json(stats);
        entry["strain"]["measured"] = "the failing state against its own normals (turned elements cannot be told)";
        if (!show_last(state)) shown = "the failing state has non-finite positions: not rendered or exported";
      }
      contact = images.write_contact_sheet(out);
    } catch (const std::exception& e) {
      shown = std::string("the failing state could not be shown: ") + e.what();
    }
    if (!shown.empty()) entry["output"] = shown;
    if (kind != Failed::Output) {
      steps.push_back(std::move(entry));
      totals.add_failure(stage);
    }
    try {
      write_report("failed", line);
      std::fprintf(stderr, "taut: report (status failed): %s\n", report_path.string().c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "taut: the report could not be written either: %s\n", e.what());
    }
    return 1;
  };

  StopSignals signals;
  State last;  // the last completed state: a signal abandons the step in progress
  int failed_step = state.step;
  std::string stage = "start";
  try {
    if (frames) images.open(scene, model);  // the only place a GL context is made
    // a resumed state keeps the element strains its step measured (against that step's start normals)
    if (!opt.resume) {
      measure_state(model, state, ov.strain);
      if (frames) images.write(scene, model, state, ov);
      meshes.write(model, state);
    }
    Progress progress(scene.name, scene.sim.steps, !opt.quiet, true, completed_at_start);
    const Stopwatch clock;
    double last_report = 0, report_cost = 0;
    last = state;
    while (state.step < scene.sim.steps && !stop_requested()) {
      failed_step = state.step;
      stage = "step";
      StepReport r;
      try {
        r = sim->advance();
      } catch (const SceneError& e) {
        if (stop_requested()) break;  // the script gave way to the signal
        return fail(failed_step, "on_step", e.what(), Failed::OnStep);
      } catch (const StepError& e) {
        return fail(e.step, e.stage, e.detail, Failed::Stage);
      } catch (const StopRequested&) {
        break;
      }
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
      totals.add(r);
      steps.push_back(std::move(sj));
      const bool frame_step = state.step % scene.render.every == 0;
      stage = "render";
      if (frames && frame_step) {
        images.write(scene, model, state, ov);
        steps.back()["wall_s"]["render"] = images.last_render_s();
        steps.back()["wall_s"]["write"] = images.last_write_s();
      }
      stage = "export";
      if (frame_step) meshes.write(model, state);
      last = state;
      stage = "checkpoint";
      if (opt.checkpoint_every > 0 && state.step % opt.checkpoint_every == 0) save_checkpoint(state);
      stage = "report";
      if (clock.seconds() - last_report >= std::max(kReportInterval, kReportShare * report_cost)) {
        const Stopwatch write_clock;
        write_report("running", "");
        report_cost = write_clock.seconds();
        last_report = clock.seconds();
      }
      progress.update(state.step, clock.seconds(), state.t);
    }
    failed_step = state.step;
    if (stop_requested()) {  // SIGINT or SIGTERM: keep the last completed state, say where it is
      state = last;
      const int sig = signals.signal();
      const std::string name = StopSignals::name(sig);
      stage = "checkpoint";
      save_checkpoint(state);
      stage = "render";
      show_last(state);
      contact = images.write_contact_sheet(out);
      stage = "report";
      write_report("interrupted", "stopped by " + name + " during step " + std::to_string(state.step) + "; the " +
                                      std::to_string(state.step) + " completed steps are kept");
      std::fprintf(stderr,
                   "taut: stopped by %s during step %d: the step in progress was abandoned; report %s, checkpoint "
                   "%s (taut run %s --out %s --resume continues)\n",
                   name.c_str(), state.step, report_path.string().c_str(), (out / checkpoint_file).string().c_str(),
                   shell_quote(opt.scene).c_str(), shell_quote(opt.out).c_str());
      return 128 + sig;
    }
    stage = "render";
    show_last(state);
    contact = images.write_contact_sheet(out);
    stage = "report";
    write_report(totals.degraded() > 0 ? "degraded" : "ok", "");
  } catch (const OutputError& e) {
    return fail(failed_step, e.stage, e.what(), Failed::Output);
  } catch (const RenderError& e) {
    return fail(failed_step, "render", e.what(), Failed::Output);
  } catch (const std::exception& e) {  // a write that failed (report, checkpoint), or anything else
    return fail(failed_step, stage, e.what(), Failed::Output);
  }

  if (totals.degraded() > 0)
    std::fprintf(stderr, "taut: %s: %d of %d steps broke a guarantee (summary.verdicts in %s)\n", opt.scene.c_str(),
                 totals.degraded(), totals.steps(), report_path.string().c_str());
  if (!opt.quiet) {
    std::printf("%s: %d steps, %.3f s simulated\n", scene.name.c_str(), totals.steps(), state.t);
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
