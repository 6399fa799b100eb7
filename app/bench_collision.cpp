// `taut bench collision`: sdp against iiz and iiz+sl on the same scenes, detection and stepping as
// `taut run`.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "app/bench.hpp"
#include "app/plot_collision_script.hpp"
#include "app/provenance.hpp"
#include "app/report.hpp"
#include "app/simulation.hpp"
#include "app/util.hpp"
#include "engine/registry.hpp"
#include "engine/step/step.hpp"
#include "scripting/scene.hpp"

namespace fs = std::filesystem;

namespace taut {
namespace {

const std::vector<std::string> kDefaultScenes = {"ball_hits_cloth", "ball_three_layers", "twisting_cloth", "funnel",
                                                 "mannequin"};
// sdp first: the baselines' ratios are taken against it
const std::vector<std::string> kResponses = {"sdp", "iiz", "iiz+sl"};
constexpr int kQuickSteps = 10;

// A mean or median over no steps is no number: null rather than a misleading 0.
nlohmann::json stat_or_null(const std::vector<double>& v, bool med) {
  if (v.empty()) return nullptr;
  return number_or_null(med ? median(v) : mean(v));
}

// One step's collision figures, as the trace CSV holds them.
struct Row {
  int step = 0, detected = 0, iterations = 0, remaining = 0, zones = 0;
  bool failsafe = false;
  int solver_iterations = 0;
  double ccd_s = 0, response_s = 0;
  int flipped = 0;
  std::optional<double> violation;
  bool held = false;  // the step's verdict: every guarantee held
  int alternations = 0;
  std::vector<CollisionPass> passes;  // every detection pass (collisions.trace)
};

struct RunResult {
  std::string scene, response, file;
  int steps_planned = 0, triangles = 0;
  bool completed = false;
  std::string error;  // empty: none
  std::optional<int> failed_step;
  double wall_s = 0;
  std::vector<Row> rows;
};

// A name is a scene under dir; anything that looks like a path is taken as it is.
fs::path scene_path(const std::string& name, const fs::path& dir) {
  if (name.find('/') != std::string::npos || fs::path(name).extension() == ".lua") return name;
  return dir / (name + ".lua");
}

fs::path default_scenes_dir() {
  // from the repository root as the docs say to run it; else the tree this binary was built from
  if (fs::is_directory("assets/scenes")) return "assets/scenes";
  return fs::path(TAUT_SOURCE_DIR) / "assets" / "scenes";
}

int planned_steps(const Scene& scene, const BenchCollisionOptions& opt) {
  if (opt.steps) return *opt.steps;
  return opt.quick ? std::min(scene.sim.steps, kQuickSteps) : scene.sim.steps;
}

// Steps the scene with the given response exactly as `taut run` does, without frames.
RunResult run_one(const std::string& name, const fs::path& file, const std::string& response,
                  const BenchCollisionOptions& opt) {
  RunResult res;
  res.scene = name;
  res.response = response;
  res.file = file.string();
  const Stopwatch clock;
  std::optional<Progress> progress;
  try {
    // loaded afresh per run: the scene script may keep state between on_step calls
    LoadedScene loaded = load_scene(file.string());
    loaded.scene.sim.collisions->response = response;
    // one pass per step for both responses, as the paper's Table 1 compares them (iiz breaks the
    // strain limits in most steps and would otherwise be retried in substeps)
    loaded.scene.sim.substeps.enabled = false;
    // every detection pass with its time, contacts and strain: error against time within a step
    loaded.scene.sim.collisions->trace = true;
    loaded.scene.sim.steps = planned_steps(loaded.scene, opt);
    res.steps_planned = loaded.scene.sim.steps;
    progress.emplace(name + " " + response, res.steps_planned, true, true);
    Simulation sim(std::move(loaded));
    res.triangles = int(sim.model().tris.size());
    sim.run(res.steps_planned, [&](const StepReport& r) {
      const CollisionReport& c = r.collisions;
      // the comparison means nothing if the override did not reach the collision stage
      if (c.active && c.solver != response)
        throw std::runtime_error("the collision stage ran response '" + c.solver + "', not '" + response + "'");
      res.rows.push_back({r.step, c.detected, c.iterations, c.remaining, c.zones, c.failsafe, c.solver_iterations,
                          c.ccd_s, c.response_s, r.strain.flipped, r.strain.max_violation, r.verdict.held(),
                          c.alternations, c.passes});
      progress->update(r.step + 1, clock.seconds());
    });
    res.completed = true;
  } catch (const StepError& e) {
    res.error = e.what();
    res.failed_step = e.step;
  } catch (const std::exception& e) {
    // a scene script error in on_step, or a failure building the model: the run ends there too
    res.error = e.what();
    res.failed_step = int(res.rows.size());
  }
  res.wall_s = clock.seconds();
  if (progress)
    progress->finish(int(res.rows.size()), res.wall_s, res.completed ? "completed" : "failed: " + res.error);
  return res;
}

// traces/SCENE_RESPONSE.csv's detection passes: traces/SCENE_RESPONSE_passes.csv
std::string passes_csv_name(const std::string& csv) { return csv.substr(0, csv.size() - 4) + "_passes.csv"; }

nlohmann::json run_json(const RunResult& r, const std::string& csv) {
  std::vector<double> coll, coll_contacts, ccd, resp, its_contacts, solver_its;
  double time_contacts = 0;
  long iterations = 0;
  int remaining_total = 0, remaining_max = 0, failsafe_steps = 0, max_flipped = 0, with_contacts = 0, held = 0;
  long alternations = 0;
  std::optional<double> max_violation;
  for (const Row& s : r.rows) {
    const double t = s.ccd_s + s.response_s;
    coll.push_back(t);
    ccd.push_back(s.ccd_s);
    resp.push_back(s.response_s);
    solver_its.push_back(s.solver_iterations);
    if (s.detected > 0) {
      ++with_contacts;
      coll_contacts.push_back(t);
      its_contacts.push_back(s.iterations);
      time_contacts += t;
      iterations += s.iterations;
    }
    remaining_total += s.remaining;
    remaining_max = std::max(remaining_max, s.remaining);
    failsafe_steps += s.failsafe;
    max_flipped = std::max(max_flipped, s.flipped);
    held += s.held;
    alternations += s.alternations;
    if (s.violation) max_violation = std::max(max_violation.value_or(0.0), *s.violation);
  }
  return {{"scene", r.scene},
          {"scene_file", r.file},
          {"response", r.response},
          {"steps_planned", r.steps_planned},
          {"steps", int(r.rows.size())},
          {"triangles", r.triangles},
          {"completed", r.completed},
          {"error", r.error.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.error)},
          {"failed_step", r.failed_step ? nlohmann::json(*r.failed_step) : nlohmann::json(nullptr)},
          {"steps_with_contacts", with_contacts},
          {"iterations_per_step", stat_or_null(its_contacts, false)},
          {"time_per_iteration_s", iterations > 0 ? number_or_null(time_contacts / double(iterations)) : nullptr},
          {"collision_s_per_step", stat_or_null(coll, false)},
          {"collision_s_per_step_median", stat_or_null(coll, true)},
          {"collision_s_per_step_with_contacts", stat_or_null(coll_contacts, false)},
          {"collision_s_per_step_with_contacts_median", stat_or_null(coll_contacts, true)},
          {"ccd_s_per_step", stat_or_null(ccd, false)},
          {"response_s_per_step", stat_or_null(resp, false)},
          {"remaining_total", remaining_total},
          {"remaining_max", remaining_max},
          {"failsafe_steps", failsafe_steps},
          {"max_flipped", max_flipped},
          {"max_strain_violation", max_violation ? number_or_null(*max_violation) : nullptr},
          {"solver_iterations_per_step", stat_or_null(solver_its, false)},
          // the guarantees reached: steps whose verdict held every one (no contact left, nothing
          // turned over, every limit met), and whether every planned step ran and held
          {"steps_held", held},
          {"all_held", r.completed && held == int(r.rows.size())},
          {"alternations_per_step",
           r.rows.empty() ? nlohmann::json(nullptr) : number_or_null(double(alternations) / double(r.rows.size()))},
          {"wall_s", r.wall_s},
          {"trace_csv", csv},
          {"passes_csv", passes_csv_name(csv)}};
}

// A whole file or none (a message on stderr when it cannot be written).
bool write_text(const fs::path& path, const std::string& text) {
  try {
    write_file_atomically(path.string(), text);
    return true;
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "taut bench collision: %s\n", e.what());
    return false;
  }
}

bool write_passes(const fs::path& path, const RunResult& r) {
  std::ostringstream f;
  f << "step,pass,t_s,contacts,violation,flipped,check\n";
  char buf[256];
  for (const Row& s : r.rows)
    for (size_t k = 0; k < s.passes.size(); ++k) {
      const CollisionPass& p = s.passes[k];
      std::snprintf(buf, sizeof buf, "%d,%zu,%.6e,%d,%.6e,%d,%d\n", s.step, k, p.t_s, p.contacts, p.violation,
                    p.flipped, int(p.check));
      f << buf;
    }
  return write_text(path, f.str());
}

bool write_trace(const fs::path& path, const RunResult& r) {
  std::ostringstream f;
  f << "step,detected,iterations,remaining,zones,failsafe,solver_iterations,ccd_s,response_s,flipped,held,"
       "alternations\n";
  char buf[256];
  for (const Row& s : r.rows) {
    std::snprintf(buf, sizeof buf, "%d,%d,%d,%d,%d,%d,%d,%.6e,%.6e,%d,%d,%d\n", s.step, s.detected, s.iterations,
                  s.remaining, s.zones, int(s.failsafe), s.solver_iterations, s.ccd_s, s.response_s, s.flipped,
                  int(s.held), s.alternations);
    f << buf;
  }
  return write_text(path, f.str());
}

// A response's name in a file name ("iiz+sl" as "iiz_sl").
std::string file_name(std::string r) {
  std::replace(r.begin(), r.end(), '+', '_');
  return r;
}

// a / b where both are numbers and b is not 0
nlohmann::json ratio(const nlohmann::json& a, const nlohmann::json& b) {
  if (!a.is_number() || !b.is_number() || b.get<double>() == 0) return nullptr;
  return number_or_null(a.get<double>() / b.get<double>());
}

std::string fmt(const nlohmann::json& v, const char* f) {
  if (!v.is_number()) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v.get<double>());
  return buf;
}

}  // namespace

// One function: input checks before the first long run, then one pass over scenes and responses
// that writes each result as it comes; the table and plots at the end read only bench.json.
int bench_collision(const BenchCollisionOptions& opt) {
  const char* me = "taut bench collision";
  const fs::path dir = opt.scenes_dir.empty() ? default_scenes_dir() : fs::path(opt.scenes_dir);
  const std::vector<std::string>& names = opt.scenes.empty() ? kDefaultScenes : opt.scenes;
  std::vector<std::string> responses;  // in kResponses' order, whatever order --response gave
  for (const std::string& r : kResponses)
    if (opt.responses.empty() || std::find(opt.responses.begin(), opt.responses.end(), r) != opt.responses.end())
      responses.push_back(r);
  for (const std::string& r : opt.responses)
    if (std::find(kResponses.begin(), kResponses.end(), r) == kResponses.end()) {
      std::fprintf(stderr, "%s: --response must be one of %s, got '%s'\n", me, quoted_names(kResponses).c_str(),
                   r.c_str());
      return 2;
    }
  // bad input is found before the first (long) run: every scene exists and handles collisions
  std::vector<fs::path> files;
  for (const std::string& n : names) {
    const fs::path p = scene_path(n, dir);
    if (!fs::is_regular_file(p)) {
      std::fprintf(stderr, "%s: scene %s: no such file %s\n", me, n.c_str(), p.string().c_str());
      return 2;
    }
    try {
      const LoadedScene s = load_scene(p.string());
      if (!s.scene.sim.collisions) {
        std::fprintf(stderr, "%s: scene %s (%s) has no collisions (no 'collisions' table, no obstacles)\n", me,
                     n.c_str(), p.string().c_str());
        return 2;
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: scene %s: %s\n", me, n.c_str(), e.what());
      return 2;
    }
    // results and traces are named by the stem: two scenes of one stem would overwrite each other
    for (const fs::path& f : files)
      if (f.stem() == p.stem()) {
        std::fprintf(stderr, "%s: scene %s is given twice (%s, %s)\n", me, p.stem().c_str(), f.c_str(), p.c_str());
        return 2;
      }
    files.push_back(p);
  }
  const fs::path out(opt.out);
  std::error_code ec;
  fs::create_directories(out / "traces", ec);
  if (ec) {
    std::fprintf(stderr, "%s: %s: %s\n", me, opt.out.c_str(), ec.message().c_str());
    return 2;
  }

  nlohmann::json j = {{"bench", "collision"},
                      {"provenance", provenance()},
                      {"machine", machine_description()},
                      {"command", opt.command},
                      {"quick", opt.quick},
                      {"substeps", false},  // both responses run one pass per step (run_one)
                      {"steps_override", opt.steps ? nlohmann::json(*opt.steps) : nlohmann::json(nullptr)},
                      {"responses", responses}};
  j["runs"] = nlohmann::json::array();
  j["comparison"] = nlohmann::json::array();
  bool sdp_failed = false;
  for (size_t k = 0; k < names.size(); ++k) {
    // a path given as --scene is named by its stem in the results
    const std::string name = files[k].stem().string();
    std::map<std::string, nlohmann::json> by;
    for (const std::string& response : responses) {
      const RunResult r = run_one(name, files[k], response, opt);
      if (response == "sdp" && !r.completed) sdp_failed = true;
      const std::string csv = "traces/" + name + "_" + file_name(response) + ".csv";
      if (!write_trace(out / csv, r) || !write_passes(out / passes_csv_name(csv), r)) {
        std::fprintf(stderr, "%s: cannot write %s\n", me, (out / csv).string().c_str());
        return 1;
      }
      by[response] = run_json(r, csv);
      j["runs"].push_back(by[response]);
    }
    if (!by.count("sdp")) continue;  // the ratios are the baselines' against sdp
    const auto& s = by["sdp"];
    nlohmann::json c = {{"scene", name}};
    // iiz: the paper's Table 1 comparison (the same iterations of detection, whatever the limits)
    if (by.count("iiz")) {
      const auto& i = by["iiz"];
      const bool both = s["completed"].get<bool>() && i["completed"].get<bool>();
      c["both_completed"] = both;
      c["iterations_ratio"] = both ? ratio(i["iterations_per_step"], s["iterations_per_step"]) : nullptr;
      c["speedup"] = both ? ratio(i["collision_s_per_step"], s["collision_s_per_step"]) : nullptr;
      c["speedup_with_contacts"] =
          both ? ratio(i["collision_s_per_step_with_contacts"], s["collision_s_per_step_with_contacts"]) : nullptr;
    }
    // iiz+sl: the pipeline a user would otherwise pick; its time against sdp's means most where
    // both reached every guarantee in every step
    if (by.count("iiz+sl")) {
      const auto& b = by["iiz+sl"];
      const bool both = s["completed"].get<bool>() && b["completed"].get<bool>();
      c["iiz_sl"] = {
          {"both_completed", both},
          {"same_guarantees", s["all_held"].get<bool>() && b["all_held"].get<bool>()},
          {"speedup", both ? ratio(b["collision_s_per_step"], s["collision_s_per_step"]) : nullptr},
          {"speedup_with_contacts",
           both ? ratio(b["collision_s_per_step_with_contacts"], s["collision_s_per_step_with_contacts"]) : nullptr}};
    }
    j["comparison"].push_back(c);
  }
  const fs::path json_path = out / "bench.json";
  try {
    write_json(json_path.string(), j);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", me, e.what());
    return 1;
  }

  std::printf("%-18s %-6s %7s %6s %8s %8s %10s %10s %7s %9s %8s %8s  %s\n", "scene", "resp", "steps", "tris", "contact",
              "it/step", "s/it", "coll s/st", "held", "remain", "failsafe", "flipped", "status");
  for (const auto& r : j["runs"])
    std::printf("%-18s %-6s %7d %6d %8d %8s %10s %10s %7d %9d %8d %8d  %s\n", r["scene"].get<std::string>().c_str(),
                r["response"].get<std::string>().c_str(), r["steps"].get<int>(), r["triangles"].get<int>(),
                r["steps_with_contacts"].get<int>(), fmt(r["iterations_per_step"], "%.2f").c_str(),
                fmt(r["time_per_iteration_s"], "%.3g").c_str(), fmt(r["collision_s_per_step"], "%.3g").c_str(),
                r["steps_held"].get<int>(), r["remaining_total"].get<int>(), r["failsafe_steps"].get<int>(),
                r["max_flipped"].get<int>(),
                r["completed"].get<bool>() ? "completed" : ("failed at step " + r["failed_step"].dump()).c_str());
  for (const auto& c : j["comparison"]) {
    if (c.contains("speedup"))
      std::printf("%s: iiz/sdp iterations per step %s, collision time per step %s\n",
                  c["scene"].get<std::string>().c_str(), fmt(c["iterations_ratio"], "%.2fx").c_str(),
                  fmt(c["speedup"], "%.2fx").c_str());
    if (c.contains("iiz_sl"))
      std::printf("%s: iiz+sl/sdp collision time per step %s (%s)\n", c["scene"].get<std::string>().c_str(),
                  fmt(c["iiz_sl"]["speedup"], "%.2fx").c_str(),
                  c["iiz_sl"]["same_guarantees"].get<bool>() ? "both held every guarantee in every step"
                                                             : "not both held every guarantee in every step");
  }

  if (opt.plots && run_plot_script(me, opt.out, "plot_collision.py", kPlotCollisionScript) != 0) return 1;
  std::printf("%s\n", json_path.c_str());
  if (sdp_failed) std::fprintf(stderr, "%s: an sdp run failed (see the table and bench.json's errors)\n", me);
  return sdp_failed ? 1 : 0;
}

const std::vector<std::string>& collision_default_scenes() { return kDefaultScenes; }

}  // namespace taut
