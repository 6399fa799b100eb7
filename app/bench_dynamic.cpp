// `taut bench strain`'s dynamic cases (issue 18): hanging_cloth's sheet stepped for 40 steps under
// tight limits, at 18,432 triangles and under a heavy load, in local, global and auto mode, with
// the strain stage's time, ipm iterations, frame rounds and zones per step. Each run is a Lua scene
// written to DIR/scenes/, so that `taut run` reproduces it.
#include "app/bench_dynamic.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "app/simulation.hpp"
#include "app/util.hpp"
#include "engine/timer.hpp"
#include "scripting/scene.hpp"

namespace taut {
namespace {

// hanging_cloth.lua's scene with its resolution, limits and density changed, no frames
std::string hanging_scene(const DynamicCase& c, const std::string& mode) {
  std::ostringstream s;
  s << "-- taut bench strain, dynamic case " << c.name << " (" << mode << "): " << c.description << "\n"
    << "return {\n  name = \"" << c.name << "_" << mode << "\",\n  dt = 1 / 100, steps = " << c.steps
    << ",\n  gravity = {0, -9.81, 0},\n"
    << "  materials = { cotton = { kind = \"cloth\", density = " << bench_number(c.density)
    << ", stretch = 500, shear = 50, bend = 3e-5,\n"
    << "    damping = { mass = 0.05 }, strain_limits = {" << bench_number(c.lo) << ", " << bench_number(c.hi) << "},\n"
    << "    strain_limiting = { solver = \"ipm\", mode = \"" << mode << "\" } } },\n"
    << "  meshes = { { name = \"sheet\", material = \"cotton\",\n"
    << "    grid = { size = {1, 1}, resolution = {" << c.cells << ", " << c.cells
    << "}, center = {0, 1, 0}, plane = \"xz\" } } },\n"
    << "  pins = { { name = \"corners\", mesh = \"sheet\",\n"
    << "    where = function(x, y, z) return z > 0.49 and math.abs(x) > 0.49 end } },\n"
    << "  render = false,\n}\n";
  return s.str();
}

struct BudgetOut : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct StepRow {
  double strain_s = 0;
  int iterations = 0, rounds = 0, zones = 0, at_limit = 0;
  std::string mode_used;
  double max_violation = 0;  // the verdict's, over every enforced limit
  int flipped = 0;
};

struct RunResult {
  std::vector<StepRow> steps;
  std::string stopped;  // why the run ended early (budget, failure), empty when it ran every step
  double wall_s = 0;
};

RunResult run_once(const std::filesystem::path& scene, const DynamicCase& c) {
  RunResult res;
  const Stopwatch clock;
  try {
    LoadedScene loaded = load_scene(scene.string());
    Simulation sim(std::move(loaded));
    sim.run(c.steps, [&](const StepReport& r) {
      StepRow row;
      for (const StageTime& st : r.wall)
        if (st.name == "strain") row.strain_s = st.seconds;
      row.iterations = r.limiting.iterations;
      row.rounds = r.limiting.rounds;
      row.zones = r.limiting.zones;
      row.at_limit = r.limiting.at_limit;
      row.mode_used = r.limiting.mode_used;
      row.max_violation = r.verdict.max_violation;
      row.flipped = r.verdict.flipped;
      res.steps.push_back(row);
      if (clock.seconds() > c.budget_s && int(res.steps.size()) < c.steps)
        throw BudgetOut("its budget of " + bench_number(c.budget_s) + " s ran out after " +
                        std::to_string(res.steps.size()) + " of " + std::to_string(c.steps) + " steps");
    });
  } catch (const BudgetOut& e) {
    res.stopped = e.what();
  } catch (const std::exception& e) {
    res.stopped = std::string("failed: ") + e.what();
  }
  res.wall_s = clock.seconds();
  return res;
}

}  // namespace

std::vector<DynamicCase> dynamic_cases(bool quick) {
  const int steps = quick ? 6 : 40;
  const double budget = quick ? 60 : 300;
  std::vector<DynamicCase> out;
  auto add = [&](std::string name, const std::string& about, int cells, double lo, double hi, double density) {
    DynamicCase c;
    c.name = std::move(name);
    c.cells = quick ? std::min(cells, 12) : cells;
    c.description = about + ", " + std::to_string(2 * c.cells * c.cells) + " triangles";
    c.lo = lo;
    c.hi = hi;
    c.density = density;
    c.steps = steps;
    c.budget_s = budget;
    out.push_back(std::move(c));
  };
  add("dynamic_tight", "hanging_cloth's sheet at limits [0.999, 1.001]", 32, 0.999, 1.001, 0.1);
  add("dynamic_large", "hanging_cloth's set-up, finer, at limits [0.99, 1.01]", 96, 0.99, 1.01, 0.1);
  add("dynamic_heavy", "hanging_cloth's sheet at 50 kg/m^2 (500 times its density), limits [0.95, 1.05]", 32, 0.95,
      1.05, 50);
  add("dynamic_hanging_cloth", "hanging_cloth's sheet as shipped, limits [0.95, 1.05]", 32, 0.95, 1.05, 0.1);
  return out;
}

nlohmann::json run_dynamic_case(const DynamicCase& c, const std::filesystem::path& out, int repeats, bool& failed) {
  namespace fs = std::filesystem;
  fs::create_directories(out / "scenes");
  nlohmann::json jc = {{"case", c.name},
                       {"description", c.description},
                       {"triangles", 2 * c.cells * c.cells},
                       {"limits", {c.lo, c.hi}},
                       {"density", c.density},
                       {"steps", c.steps},
                       {"budget_s", c.budget_s},
                       {"repeats", repeats}};
  jc["runs"] = nlohmann::json::array();
  std::map<std::string, double> medians;
  for (const std::string mode : {"local", "global", "auto"}) {
    const fs::path scene = out / "scenes" / (c.name + "_" + mode + ".lua");
    write_file_atomically(scene.string(), hanging_scene(c, mode));
    std::vector<double> run_medians;
    RunResult last;
    for (int k = 0; k < std::max(1, repeats); ++k) {
      last = run_once(scene, c);
      std::vector<double> t;
      for (const StepRow& s : last.steps) t.push_back(s.strain_s);
      run_medians.push_back(median(t));
      std::fprintf(stderr, "  %-7s run %d: %zu steps, strain stage median %.4f s%s%s\n", mode.c_str(), k + 1,
                   last.steps.size(), run_medians.back(), last.stopped.empty() ? "" : "; ", last.stopped.c_str());
      if (last.stopped.rfind("failed", 0) == 0) failed = true;
    }
    const std::string csv = "traces/" + c.name + "_" + mode + ".csv";
    {
      std::ostringstream f;
      f << "step,strain_s,iterations,rounds,zones,at_limit,mode_used,max_violation,flipped\n";
      char buf[256];
      for (size_t i = 0; i < last.steps.size(); ++i) {
        const StepRow& s = last.steps[i];
        std::snprintf(buf, sizeof buf, "%zu,%.6f,%d,%d,%d,%d,%s,%.6e,%d\n", i, s.strain_s, s.iterations, s.rounds,
                      s.zones, s.at_limit, s.mode_used.c_str(), s.max_violation, s.flipped);
        f << buf;
      }
      write_file_atomically((out / csv).string(), f.str());
    }
    std::vector<double> its, rounds;
    double viol = 0;
    int flipped = 0, global_steps = 0;
    for (const StepRow& s : last.steps) {
      its.push_back(s.iterations);
      rounds.push_back(s.rounds);
      viol = std::max(viol, s.max_violation);
      flipped = std::max(flipped, s.flipped);
      if (s.mode_used == "global") ++global_steps;
    }
    const double med = median(run_medians);
    medians[mode] = med;
    jc["runs"].push_back({{"mode", mode},
                          {"scene", scene.string()},
                          {"steps_run", last.steps.size()},
                          {"stopped", last.stopped},
                          {"strain_s_median", med},
                          {"strain_s_median_per_run", run_medians},
                          {"iterations_median", median(its)},
                          {"rounds_median", median(rounds)},
                          {"global_steps", global_steps},
                          {"max_violation", viol},
                          {"flipped", flipped},
                          {"wall_s", last.wall_s},
                          {"trace_csv", csv}});
  }
  const double best = std::min(medians["local"], medians["global"]);
  jc["auto_over_best"] = best > 0 ? medians["auto"] / best : 0.0;
  return jc;
}

}  // namespace taut
