// `taut bench stability`: a matrix of stiff and extreme cases (issue 17), each a Lua scene written
// to DIR/scenes/ (so that `taut run` reproduces any cell) and stepped as `taut run` steps it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

#include "app/bench.hpp"
#include "app/plot_stability_script.hpp"
#include "app/provenance.hpp"
#include "app/report.hpp"
#include "app/simulation.hpp"
#include "app/util.hpp"
#include "engine/step/verdict.hpp"
#include "engine/timer.hpp"
#include "scripting/scene.hpp"

namespace fs = std::filesystem;

namespace taut {
namespace {

// A cell passes its energy check when the energy never exceeds its start by more than this
// fraction of the energy the run exchanged (largest |E - E0|): backward Euler and the projections
// only take energy out, so anything above rounding and Newton's tolerance is growth.
constexpr double kEnergyGrowth = 1e-3;
// No substep may take more than this many times the cell's median substep (issue 17).
constexpr double kSubstepSpread = 20.0;

struct Cell {
  std::string name;
  std::string about;  // what it stresses, one line
  std::string lua;    // the scene; "file:PATH" for a shipped one
  int steps = 10;
  double budget_s = 60;  // wall time for the whole cell
  // the time rules (budget, substep spread) fail the cell; off (--no-timing-rules), they are
  // only reported: on a shared machine or in CI a timing is noise, not a regression
  bool timing_rules = true;
  bool driven = false;  // scripted pins or moving obstacles: no energy check
  // non-empty: the right outcome is a failure whose message contains this (a clean stop)
  std::string expect_failure;
  std::function<void(const fs::path&)> inputs;  // writes the mesh files the scene reads, if any
};

// A square sheet of `n` x `n` cells and side `size` m in the XY plane, hanging by its top corners.
struct SheetCell {
  int n = 16;
  double size = 1.0;
  double dt = 0.01;
  int steps = 30;
  double stretch = 500, density = 0.1;
  double lo = 0.95, hi = 1.05;
  std::string mode = "global";
  std::string mesh;   // a mesh file instead of the grid
  std::string extra;  // more top-level keys
};

std::string sheet_scene(const SheetCell& c) {
  const double h = c.size / 2, eps = c.size * 1e-6;
  std::ostringstream s;
  s << "return {\n  dt = " << bench_number(c.dt) << ", steps = " << c.steps << ",\n"
    << "  materials = { cloth = { kind = \"cloth\", density = " << bench_number(c.density)
    << ", stretch = " << bench_number(c.stretch) << ", shear = " << bench_number(c.stretch / 10) << ",\n"
    << "    strain_limits = {" << bench_number(c.lo) << ", " << bench_number(c.hi) << "}, strain_limiting = { mode = \""
    << c.mode << "\" } } },\n";
  if (c.mesh.empty())
    s << "  meshes = { { name = \"sheet\", material = \"cloth\", grid = { size = {" << bench_number(c.size) << ", "
      << bench_number(c.size) << "}, resolution = {" << c.n << ", " << c.n << "}, plane = \"xy\" } } },\n";
  else
    s << "  meshes = { { name = \"sheet\", material = \"cloth\", file = \"" << c.mesh << "\" } },\n";
  s << "  pins = { { name = \"top\", mesh = \"sheet\", where = function(x, y, z) return y > " << bench_number(h - eps)
    << " and math.abs(x) > " << bench_number(h - eps) << " end } },\n"
    << c.extra << "  render = false,\n}\n";
  return s.str();
}

// A ball of radius 0.1 m through the middle of `layers` sheets (2 cm apart) hanging by their top
// corners, at `speed` m/s.
std::string ball_scene(double speed, int layers, int n, int steps) {
  std::ostringstream s;
  s << "local meshes, pins = {}, {}\n"
    << "for k = 1, " << layers << " do\n"
    << "  meshes[k] = { name = \"layer\" .. k, material = \"cloth\", grid = { size = {1, 1}, resolution = {" << n
    << ", " << n << "}, plane = \"xy\", center = {0, 0, 0.02 * (k - 1)} } }\n"
    << "  pins[k] = { name = \"top\" .. k, mesh = \"layer\" .. k,\n"
    << "             where = function(x, y, z) return y > 0.499 and math.abs(x) > 0.499 end }\n"
    << "end\n"
    << "return {\n  dt = 0.01, steps = " << steps << ",\n"
    << "  materials = { cloth = { kind = \"cloth\", strain_limits = {0.95, 1.05}, strain_limiting = { mode = "
       "\"global\" } } },\n"
    << "  meshes = meshes, pins = pins,\n"
    << "  obstacles = { { name = \"ball\", sphere = { radius = 0.1 }, position = {0, 0, -0.15}, velocity = {0, 0, "
    << bench_number(speed) << "} } },\n"
    << "  collisions = { thickness = 2e-3 },\n  render = false,\n}\n";
  return s.str();
}

// A cantilever: a 0.5 x 0.1 x 0.1 m box of tetrahedra held at its x = -0.25 face.
std::string solid_scene(double young, int steps) {
  std::ostringstream s;
  s << "return {\n  dt = 0.01, steps = " << steps << ",\n"
    << "  materials = { rubber = { kind = \"solid\", density = 1000, young = " << bench_number(young)
    << ", poisson = 0.49,\n    strain_limits = {0.95, 1.05} } },\n"
    << "  meshes = { { name = \"beam\", material = \"rubber\", box = { size = {0.5, 0.1, 0.1}, resolution = {10, 2, 2} "
       "} } },\n"
    << "  pins = { { name = \"wall\", mesh = \"beam\", where = function(x, y, z) return x < -0.2499 end } },\n"
    << "  render = false,\n}\n";
  return s.str();
}

// An OBJ grid of nx x ny cells over w x h m in the XY plane (centred), each vertex moved out of
// the plane by up to `crumple` m (a fixed seed): the rest shape the scene reads.
void write_grid_obj(const fs::path& path, int nx, int ny, double w, double h, double crumple) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::ostringstream f;
  char buf[128];
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double z = crumple > 0 ? crumple * u(rng) : 0.0;
      std::snprintf(buf, sizeof buf, "v %.9g %.9g %.9g\n", -w / 2 + w * i / nx, -h / 2 + h * j / ny, z);
      f << buf;
    }
  auto id = [&](int i, int j) { return j * (nx + 1) + i + 1; };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      f << "f " << id(i, j) << ' ' << id(i + 1, j) << ' ' << id(i + 1, j + 1) << '\n';
      f << "f " << id(i, j) << ' ' << id(i + 1, j + 1) << ' ' << id(i, j + 1) << '\n';
    }
  write_file_atomically(path.string(), f.str());
}

std::vector<Cell> cells(bool quick) {
  std::vector<Cell> out;
  auto sheet = [&](std::string name, std::string about, SheetCell c, double budget, std::string expect = "") {
    Cell cell;
    cell.name = std::move(name);
    cell.about = std::move(about);
    cell.lua = sheet_scene(c);
    cell.steps = c.steps;
    cell.budget_s = budget;
    cell.expect_failure = std::move(expect);
    out.push_back(std::move(cell));
  };
  const int steps = quick ? 10 : 40;
  for (double k : {1.0, 500.0, 1e5, 1e7}) {
    SheetCell c;
    c.stretch = k;
    c.steps = steps;
    char name[32];
    std::snprintf(name, sizeof name, "stretch_%g", k);
    sheet(name, "cloth stretch stiffness " + bench_number(k) + " N/m, 16 x 16 cells hanging by two corners", c, 120);
  }
  for (double young : {50.0, 2e11}) {
    Cell cell;
    char name[32];
    std::snprintf(name, sizeof name, "solid_young_%g", young);
    cell.name = name;
    cell.about =
        "a strain-limited cantilever of tetrahedra, Young's modulus " + bench_number(young) + " Pa, Poisson 0.49";
    cell.steps = steps;
    cell.lua = solid_scene(young, cell.steps);
    cell.budget_s = 120;
    out.push_back(std::move(cell));
  }
  {
    SheetCell c;
    c.dt = 1.0 / 2000;
    c.steps = quick ? 40 : 200;
    sheet("dt_1/2000", "dt 1/2000 s", c, 120);
    c.dt = 0.25;
    c.steps = quick ? 4 : 10;
    sheet("dt_1/4", "dt 1/4 s", c, 120);
  }
  {
    SheetCell c;
    c.steps = steps;
    c.lo = 0.999;
    c.hi = 1.001;
    sheet("limits_0.999_1.001", "limits [0.999, 1.001]", c, 180);
    c.lo = 0.5;
    c.hi = 2.0;
    c.stretch = 5;  // soft enough for gravity to reach the wide limits
    sheet("limits_0.5_2", "limits [0.5, 2.0] on a 5 N/m sheet", c, 120);
  }
  if (!quick) {
    SheetCell c;
    c.n = 96;  // 18,432 triangles
    c.steps = 3;
    c.lo = 0.99;
    c.hi = 1.01;
    sheet("large_18k_0.99_1.01", "18,432 triangles at [0.99, 1.01]", c, 600);
  }
  {
    SheetCell c;
    c.n = quick ? 16 : 32;
    c.density = 50;  // 500 times the default
    c.steps = quick ? 5 : 20;
    sheet("heavy_load", "density 50 kg/m^2 (500 times the default) on two pins", c, 300);
  }
  {
    Cell cell;
    cell.name = "twist_half_turn";
    cell.about = "one edge of a sheet turned half a turn in 0.1 s: holds to about 0.74 of it, then a clean stop";
    cell.lua = "file:assets/scenes/stability/twist_half_turn.lua";
    cell.steps = 10;
    cell.budget_s = 300;
    cell.driven = true;
    cell.expect_failure = "the strain limits allow at most";
    out.push_back(std::move(cell));
  }
  {
    Cell cell;
    cell.name = "pins_pulled_apart";
    cell.about = "the two top corners pulled 1 m apart per second: a clean infeasible stop naming them";
    SheetCell c;
    c.steps = 40;
    cell.steps = c.steps;
    c.extra = "  on_step = function(t, step) return { top = { translate = {t, 0, 0} } } end,\n";
    cell.lua = sheet_scene(c);
    // two pin groups, so that the script moves one corner: replace the single group
    const std::string one = cell.lua.substr(cell.lua.find("  pins = "));
    const std::string pins =
        "  pins = { { name = \"left\", mesh = \"sheet\", where = function(x, y, z) return y > 0.499999 and x < "
        "-0.499999 end },\n           { name = \"top\", mesh = \"sheet\", where = function(x, y, z) return y > "
        "0.499999 "
        "and x > 0.499999 end } },\n";
    cell.lua = cell.lua.substr(0, cell.lua.find("  pins = ")) + pins + one.substr(one.find('\n') + 1);
    cell.budget_s = 120;
    cell.driven = true;
    cell.expect_failure = "the strain limits allow at most";
    out.push_back(std::move(cell));
  }
  const std::vector<double> speeds = quick ? std::vector<double>{10, 30} : std::vector<double>{10, 30, 100};
  for (int layers : {1, 3})
    for (double v : speeds) {
      if (quick && layers == 3 && v > 10) continue;
      Cell cell;
      char name[48];
      std::snprintf(name, sizeof name, "ball_%gms_%s", v, layers == 1 ? "sheet" : "three_layers");
      cell.name = name;
      cell.about = "a ball of radius 0.1 m at " + bench_number(v) + " m/s through " +
                   (layers == 1 ? std::string("a sheet") : std::string("three layers")) + " hanging by two corners";
      cell.steps = quick ? 4 : 8;
      cell.lua = ball_scene(v, layers, quick ? 16 : 24, cell.steps);
      cell.budget_s = quick ? 120 : 600;
      cell.driven = true;
      out.push_back(std::move(cell));
    }
  {
    Cell cell;
    cell.name = "slivers_1e3";
    cell.about = "a 1 x 1 m sheet of 1 x 1000 cells (triangles of aspect ratio 1e3), from an OBJ";
    SheetCell c;
    c.steps = quick ? 5 : 20;
    c.mesh = "slivers.obj";
    cell.lua = sheet_scene(c);
    cell.steps = c.steps;
    cell.budget_s = 300;
    cell.inputs = [](const fs::path& dir) { write_grid_obj(dir / "slivers.obj", 1, 1000, 1.0, 1.0, 0.0); };
    out.push_back(std::move(cell));
  }
  {
    Cell cell;
    cell.name = "crumpled";
    cell.about = "a 16 x 16 sheet whose rest shape is crumpled (vertices up to 2 cm out of plane), from an OBJ";
    SheetCell c;
    c.steps = steps;
    c.mesh = "crumpled.obj";
    cell.lua = sheet_scene(c);
    cell.steps = c.steps;
    cell.budget_s = 120;
    cell.inputs = [](const fs::path& dir) { write_grid_obj(dir / "crumpled.obj", 16, 16, 1.0, 1.0, 0.02); };
    out.push_back(std::move(cell));
  }
  for (double size : {0.01, 1000.0}) {
    SheetCell c;
    c.size = size;
    c.dt = 0.01 * std::sqrt(size);  // the same motion at the scale's own time, sqrt(size / g)
    c.steps = steps;
    sheet(size < 1 ? "sheet_1cm" : "sheet_1km", "a " + std::string(size < 1 ? "1 cm" : "1 km") + " sheet", c, 120);
  }
  return out;
}

struct CellResult {
  bool pass = false;
  bool nonfinite = false;
  double max_violation = 0;
  int flipped = 0, remaining = 0, substeps_max = 1, degraded_steps = 0, steps = 0;
  std::optional<double> energy_growth;
  double projection_energy = 0;  // J: the strain projections' energy gains, summed over the steps
  double wall_s = 0, max_step_s = 0, max_substep_ratio = 0;
  std::string message;
  Points final_x;  // for the convergence study
};

// One row of stability.json.
nlohmann::json cell_json(const Cell& c, const fs::path& scene, const CellResult& r) {
  return {{"case", c.name},
          {"about", c.about},
          {"scene", scene.string()},
          {"steps", c.steps},
          {"steps_run", r.steps},
          {"budget_s", c.budget_s},
          {"pass", r.pass},
          {"nonfinite", r.nonfinite},
          {"max_violation", r.max_violation},
          {"flipped", r.flipped},
          {"remaining", r.remaining},
          {"energy_growth", r.energy_growth ? nlohmann::json(*r.energy_growth) : nullptr},
          {"projection_energy_J", r.projection_energy},
          {"substeps_max", r.substeps_max},
          {"degraded_steps", r.degraded_steps},
          {"wall_s", r.wall_s},
          {"max_step_s", r.max_step_s},
          {"max_substep_ratio", r.max_substep_ratio},
          {"message", r.message}};
}

CellResult run_cell(const Cell& c, const fs::path& scene_file) {
  CellResult res;
  const Stopwatch clock;
  std::vector<double> substep_s;
  std::optional<std::string> failure;
  double e0 = 0, e_max = -INFINITY, exchanged = 0;
  bool over_budget = false;
  try {
    LoadedScene loaded = load_scene(scene_file.string());
    loaded.scene.sim.steps = c.steps;
    Simulation sim(std::move(loaded));
    e0 = mechanical_energy(sim.model(), sim.state());
    sim.run(c.steps, [&](const StepReport& r) {
      ++res.steps;
      const State& s = sim.state();
      if (!s.x.allFinite() || !s.v.allFinite()) res.nonfinite = true;
      res.max_violation = std::max(res.max_violation, r.verdict.max_violation);
      res.flipped = std::max(res.flipped, r.verdict.flipped);
      res.remaining += r.verdict.remaining;
      res.substeps_max = std::max(res.substeps_max, r.substeps);
      res.max_step_s = std::max(res.max_step_s, r.total);
      substep_s.push_back((r.total - r.discarded) / r.substeps);
      if (!r.verdict.held()) {
        ++res.degraded_steps;
        if (res.message.empty()) res.message = "step " + std::to_string(r.step) + ": " + r.verdict.broken();
      }
      if (r.limiting.active) res.projection_energy += std::max(0.0, r.limiting.energy_change);
      const double e = r.energy;
      e_max = std::max(e_max, e);
      exchanged = std::max(exchanged, std::abs(e - e0));
      if (res.nonfinite)
        throw std::runtime_error("a position or velocity is not finite after step " + std::to_string(r.step));
      if (clock.seconds() > c.budget_s && res.steps < c.steps && !over_budget) {
        over_budget = true;
        if (c.timing_rules)
          throw std::runtime_error("the cell's budget of " + bench_number(c.budget_s) + " s ran out after " +
                                   std::to_string(res.steps) + " of " + std::to_string(c.steps) + " steps");
      }
    });
    res.final_x = sim.state().x;
  } catch (const StepError& e) {
    failure = e.what();
  } catch (const std::exception& e) {
    failure = std::string("not a clean stop: ") + e.what();
  }
  res.wall_s = clock.seconds();
  if (!c.driven && res.steps > 0 && exchanged > 0) res.energy_growth = std::max(0.0, e_max - e0) / exchanged;
  if (!substep_s.empty()) {
    const double med = median(substep_s);
    for (double s : substep_s) res.max_substep_ratio = std::max(res.max_substep_ratio, med > 0 ? s / med : 0.0);
  }
  std::vector<std::string> why;
  if (!c.expect_failure.empty()) {
    if (!failure)
      why.push_back("expected a clean stop (\"" + c.expect_failure + "\"), the run finished");
    else if (failure->find(c.expect_failure) == std::string::npos)
      why.push_back("stopped, but not as expected: " + *failure);
    else
      res.message = "stopped as expected: " + *failure;
  } else if (failure) {
    why.push_back(*failure);
  }
  if (res.nonfinite) why.push_back("non-finite values");
  if (res.degraded_steps > 0) why.push_back(std::to_string(res.degraded_steps) + " step(s) broke a guarantee");
  if (res.energy_growth && *res.energy_growth > kEnergyGrowth)
    why.push_back("energy grew by " + bench_number(*res.energy_growth) + " of the energy exchanged (" +
                  bench_number(std::max(0.0, e_max - e0)) + " J; the strain projections added " +
                  bench_number(res.projection_energy) + " J over the run)");
  if (res.max_substep_ratio > kSubstepSpread && c.timing_rules)
    why.push_back("a substep took " + bench_number(res.max_substep_ratio) + " times the median substep");
  res.pass = why.empty();
  if (!c.timing_rules) {  // reported, not enforced
    std::string t;
    if (over_budget) t = "over its budget of " + bench_number(c.budget_s) + " s (not enforced)";
    if (res.max_substep_ratio > kSubstepSpread)
      t += (t.empty() ? "" : "; ") + std::string("a substep took ") + bench_number(res.max_substep_ratio) +
           " times the median substep (not enforced)";
    if (!t.empty()) res.message += (res.message.empty() ? "" : "; ") + t;
  }
  if (!why.empty()) {
    std::string m;
    for (const std::string& w : why) m += (m.empty() ? "" : "; ") + w;
    res.message = m + (res.message.empty() || failure ? "" : " (first: " + res.message + ")");
  }
  return res;
}

// Hanging sheets at three resolutions and three steps: each final shape against the finest, at the
// coarsest grid's vertices (every grid's vertex (i, j) of the coarsest lies on the finer ones).
nlohmann::json convergence(const fs::path& dir, bool quick, bool timing_rules, std::vector<nlohmann::json>& rows) {
  const std::vector<int> ns = quick ? std::vector<int>{8, 16, 32} : std::vector<int>{16, 32, 64};
  const std::vector<int> rates = quick ? std::vector<int>{25, 50, 100} : std::vector<int>{50, 100, 200};
  const double t_end = quick ? 0.2 : 0.5;
  std::map<std::pair<int, int>, Points> shape;
  for (int n : ns)
    for (int rate : rates) {
      SheetCell c;
      c.n = n;
      c.dt = 1.0 / rate;
      c.steps = int(std::lround(t_end * rate));
      Cell cell;
      cell.name = "converge_" + std::to_string(n) + "_dt1/" + std::to_string(rate);
      cell.about = "a hanging sheet of " + std::to_string(n) + " x " + std::to_string(n) + " cells at dt 1/" +
                   std::to_string(rate) + " s";
      cell.lua = sheet_scene(c);
      cell.steps = c.steps;
      cell.budget_s = 600;
      cell.timing_rules = timing_rules;
      const fs::path file = dir / ("converge_" + std::to_string(n) + "_" + std::to_string(rate) + ".lua");
      write_file_atomically(file.string(), cell.lua);
      const CellResult r = run_cell(cell, file);
      // the shape counts wherever the run finished with finite positions (its own checks are its row's)
      if (r.steps == cell.steps && !r.nonfinite && r.final_x.rows() > 0) shape[{n, rate}] = r.final_x;
      rows.push_back(cell_json(cell, file, r));
    }
  const int nf = ns.back(), rf = rates.back(), n0 = ns.front();
  auto diff = [&](int n, int rate) -> nlohmann::json {
    if (!shape.count({n, rate}) || !shape.count({nf, rf})) return nullptr;
    const Points& a = shape[{n, rate}];
    const Points& b = shape[{nf, rf}];
    double d = 0;
    for (int j = 0; j <= n0; ++j)
      for (int i = 0; i <= n0; ++i) {
        const int ia = (j * (n / n0)) * (n + 1) + i * (n / n0);
        const int ib = (j * (nf / n0)) * (nf + 1) + i * (nf / n0);
        d = std::max(d, (a.row(ia) - b.row(ib)).norm());
      }
    return d;
  };
  nlohmann::json table = nlohmann::json::array();
  bool closer = true;
  std::string msg;
  for (int n : ns)
    for (int rate : rates) {
      if (n == nf && rate == rf) continue;
      table.push_back({{"cells", n}, {"dt", 1.0 / rate}, {"max_distance_m", diff(n, rate)}});
    }
  // closer with each refinement: along the mesh at the finest dt, along dt at the finest mesh
  auto check = [&](const std::vector<nlohmann::json>& seq, const std::string& what) {
    for (size_t k = 0; k + 1 < seq.size(); ++k)
      if (!seq[k].is_number() || !seq[k + 1].is_number() || seq[k + 1].get<double>() > seq[k].get<double>()) {
        closer = false;
        msg += (msg.empty() ? "" : "; ") + what + " does not get closer";
      }
  };
  std::vector<nlohmann::json> by_mesh, by_dt;
  for (int n : ns)
    if (n != nf) by_mesh.push_back(diff(n, rf));
  for (int rate : rates)
    if (rate != rf) by_dt.push_back(diff(nf, rate));
  check(by_mesh, "refining the mesh");
  check(by_dt, "refining dt");
  return {{"t_end", t_end},
          {"reference", {{"cells", nf}, {"dt", 1.0 / rf}}},
          {"distances", table},
          {"closer", closer},
          {"message", msg}};
}

}  // namespace

int bench_stability(const BenchStabilityOptions& opt) {
  const char* me = "taut bench stability";
  const fs::path out(opt.out);
  std::error_code ec;
  fs::create_directories(out / "scenes", ec);
  if (ec) {
    std::fprintf(stderr, "%s: %s: %s\n", me, opt.out.c_str(), ec.message().c_str());
    return 2;
  }
  std::vector<Cell> all = cells(opt.quick);
  if (!opt.cases.empty()) {
    std::vector<Cell> chosen;
    for (const std::string& name : opt.cases) {
      auto it = std::find_if(all.begin(), all.end(), [&](const Cell& c) { return c.name == name; });
      if (it == all.end() && name != "convergence") {
        std::string names;
        for (const Cell& c : all) names += " " + c.name;
        std::fprintf(stderr, "%s: unknown --case %s; the cases are:%s convergence\n", me, name.c_str(), names.c_str());
        return 2;
      }
      if (it != all.end()) chosen.push_back(*it);
    }
    all = std::move(chosen);
  }
  const bool with_convergence =
      opt.cases.empty() || std::find(opt.cases.begin(), opt.cases.end(), "convergence") != opt.cases.end();
  nlohmann::json j = {
      {"bench", "stability"},
      {"provenance", provenance()},
      {"machine", machine_description()},
      {"command", opt.command},
      {"quick", opt.quick},
      {"timing_rules", opt.timing_rules},
      {"criteria",
       {{"energy_growth_max", kEnergyGrowth}, {"substep_spread_max", kSubstepSpread}, {"strain_held", kStrainHeld}}}};
  std::vector<nlohmann::json> rows;
  bool all_pass = true;
  for (Cell& c : all) {
    c.timing_rules = opt.timing_rules;
    fs::path file;
    if (c.lua.rfind("file:", 0) == 0) {
      file = c.lua.substr(5);
      if (!fs::exists(file)) file = fs::path(TAUT_SOURCE_DIR) / file;
    } else {
      std::string stem = c.name;  // "dt_1/4" names no folder
      std::replace(stem.begin(), stem.end(), '/', '_');
      file = out / "scenes" / (stem + ".lua");
      write_file_atomically(file.string(), c.lua);
      if (c.inputs) c.inputs(out / "scenes");
    }
    std::printf("%-24s %s\n", c.name.c_str(), c.about.c_str());
    std::fflush(stdout);
    const CellResult r = run_cell(c, file);
    all_pass = all_pass && r.pass;
    rows.push_back(cell_json(c, file, r));
    std::printf("%-24s %s  %d/%d steps, %.1f s, max violation %.3g, substeps up to %d%s%s\n", "",
                r.pass ? "pass" : "FAIL", r.steps, c.steps, r.wall_s, r.max_violation, r.substeps_max,
                r.message.empty() ? "" : ": ", r.message.substr(0, 300).c_str());
    std::fflush(stdout);
  }
  if (with_convergence) {
    std::printf("%-24s %s\n", "convergence", "hanging sheets at three resolutions and three steps");
    std::fflush(stdout);
    const nlohmann::json conv = convergence(out / "scenes", opt.quick, opt.timing_rules, rows);
    j["convergence"] = conv;
    const bool ok = conv["closer"].get<bool>();
    bool runs_ok = true;
    for (const auto& r : rows)
      if (r["case"].get<std::string>().rfind("converge_", 0) == 0) runs_ok = runs_ok && r["pass"].get<bool>();
    all_pass = all_pass && ok && runs_ok;
    std::printf("%-24s %s%s\n", "", ok && runs_ok ? "pass" : "FAIL",
                conv["message"].get<std::string>().empty() ? "" : (": " + conv["message"].get<std::string>()).c_str());
  }
  j["cells"] = rows;
  j["pass"] = all_pass;
  const fs::path json_path = out / "stability.json";
  try {
    write_json(json_path.string(), j);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", me, e.what());
    return 1;
  }
  // the table
  std::ostringstream md;
  md << "| case | steps | pass | max violation | flipped | remaining | energy growth | substeps max | degraded | wall "
        "s "
        "| max step s | message |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  char buf[256];
  for (const auto& r : rows) {
    std::snprintf(
        buf, sizeof buf, "| %s | %d/%d | %s | %.3g | %d | %d | %s | %d | %d | %.1f | %.2f | ",
        r["case"].get<std::string>().c_str(), r["steps_run"].get<int>(), r["steps"].get<int>(),
        r["pass"].get<bool>() ? "pass" : "**fail**", r["max_violation"].get<double>(), r["flipped"].get<int>(),
        r["remaining"].get<int>(),
        r["energy_growth"].is_number() ? bench_number(r["energy_growth"].get<double>()).substr(0, 8).c_str() : "-",
        r["substeps_max"].get<int>(), r["degraded_steps"].get<int>(), r["wall_s"].get<double>(),
        r["max_step_s"].get<double>());
    std::string m = r["message"].get<std::string>();
    std::replace(m.begin(), m.end(), '|', '/');
    md << buf << m << " |\n";
  }
  if (j.contains("convergence")) {
    md << "\nConvergence (final shapes against " << j["convergence"]["reference"].dump()
       << ", at t = " << j["convergence"]["t_end"].get<double>() << " s): ";
    for (const auto& d : j["convergence"]["distances"])
      md << d["cells"].get<int>() << " cells, dt " << bench_number(d["dt"].get<double>()).substr(0, 6) << ": "
         << (d["max_distance_m"].is_number() ? bench_number(d["max_distance_m"].get<double>()).substr(0, 8) : "-")
         << " m; ";
    md << (j["convergence"]["closer"].get<bool>() ? "closer with each refinement" : "NOT closer with each refinement")
       << "\n";
  }
  try {
    write_file_atomically((out / "stability.md").string(), md.str());
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s: %s\n", me, e.what());
    return 1;
  }
  if (opt.plots && run_plot_script(me, opt.out, "plot_stability.py", kPlotStabilityScript) != 0) return 1;
  std::printf("%s\n", json_path.c_str());
  if (!all_pass) std::fprintf(stderr, "%s: some cells failed (stability.md says which and why)\n", me);
  return all_pass ? 0 : 1;
}

std::vector<std::string> stability_case_names(bool quick) {
  std::vector<std::string> names;
  for (const Cell& c : cells(quick)) names.push_back(c.name);
  names.push_back("convergence");
  return names;
}

}  // namespace taut
