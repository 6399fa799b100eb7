#include "app/bench.hpp"
#include "app/provenance.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "app/bench_dynamic.hpp"
#include "app/plot_script.hpp"
#include "app/report.hpp"
#include "app/util.hpp"
#include "bench/fixtures.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/registry.hpp"
#include "engine/solvers/solver.hpp"
#include "engine/step/model.hpp"

namespace fs = std::filesystem;

namespace taut {
namespace {

// Reference solves (issue 19): ipm this much tighter than its default 1e-8, and SDPA (about 1e-8,
// its double-precision limit here) up to this many elements, beyond which one solve takes minutes.
constexpr double kIpmReferenceTolerance = 1e-10;
constexpr size_t kSdpaReferenceElements = 20000;

struct SolverRun {
  std::string label;   // unique within a case: "ipm", "narain_arcsim", ...
  std::string solver;  // make_solver name
  SolverSettings settings;
  std::string note;
};

struct Case {
  std::string name, description;
  std::function<ProjectionProblem()> build;
  std::array<double, 2> limits;
  std::vector<SolverRun> runs;
  double target_violation = 1e-6;  // time_to_target: first trace point at or below this, none flipped
};

// A sheet of nx x ny cells (two triangles each) of size w x h in the xy-plane, unit areal density,
// deformed by (sx, sy) about its centre: the paper's Fig. 2 and Fig. 4 set-ups.
ProjectionProblem sheet_problem(int nx, int ny, double w, double h, double sx, double sy, double lo, double hi) {
  SheetSpec spec;
  spec.cells = {nx, ny};
  spec.size = {w, h};
  spec.density = 1.0 / (w * h);  // a unit mass in all
  spec.limits = std::array<double, 2>{lo, hi};
  const SimDef d = sheet_def(spec);
  const Model model = build_model(d);
  Points x = model.X;
  x.col(0) *= sx;
  x.col(1) *= sy;
  return strain_problem(model, 0, model.X, x, 0.01);
}

// The tetrahedral bar of Fig. 6: stretched to twice its length, compressed to half its height.
ProjectionProblem bar_problem(int nx, int ny, int nz, double lo, double hi) {
  SimDef d;
  MaterialDef m;
  m.name = "bar";
  m.kind = MaterialKind::Solid;
  m.solid.density = 1.0 / (1.0 * 0.2 * 0.2);
  m.strain_limits = std::array<double, 2>{lo, hi};
  d.materials.push_back(m);
  MeshDef md;
  md.name = "bar";
  md.source = MeshSource::Box;
  md.box.size = {1.0, 0.2, 0.2};
  md.box.resolution = {nx, ny, nz};
  d.meshes.push_back(md);
  const Model model = build_model(d);
  Points x = model.X;
  x.col(0) *= 2.0;
  x.col(1) *= 0.5;
  return strain_problem(model, 0, model.X, x, 0.01);
}

SolverRun ipm_run(int rounds = 10) {
  SolverRun r{"ipm", "ipm", {}, ""};
  r.settings.max_rounds = rounds;
  if (rounds == 1) r.note = "one frame round";
  return r;
}
SolverRun sdpa_run() {
  SolverRun r{"sdpa", "sdpa", {}, "SDPA 7.3, same problem, one 4x4 LMI per point for the objective"};
  return r;
}
SolverRun narain_arcsim() {
  SolverRun r{"narain_arcsim", "narain", {}, "ARCSim's caps: 100 CG iterations in all, 10 per sub-solve"};
  r.settings.max_iterations = 100;
  r.settings.narain_inner = 10;
  r.settings.tolerance = 1e-6;
  return r;
}
SolverRun narain_long(int total) {
  SolverRun r{"narain_long", "narain", {}, std::to_string(total) + " CG iterations in all, 50 per sub-solve"};
  r.settings.max_iterations = total;
  r.settings.narain_inner = 50;
  r.settings.tolerance = 1e-6;
  return r;
}

// Issue 19's settings sweep, added to each case's own runs: ipm at looser tolerances (its default
// is 1e-8) with the same rounds, and narain at 300 and 1,000 CG iterations in all (50 per
// sub-solve, as narain_long); every setting is a point of the case's Pareto plot.
void add_sweep(std::vector<SolverRun>& runs, int longit) {
  int rounds = 10;
  for (const auto& r : runs)
    if (r.label == "ipm") rounds = r.settings.max_rounds;
  for (const double tol : {1e-4, 1e-6}) {
    SolverRun r = ipm_run(rounds);
    char label[32];
    std::snprintf(label, sizeof label, "ipm_tol%.0e", tol);
    r.label = label;
    r.settings.tolerance = tol;
    r.note = "tolerance " + std::string(label + 7);
    runs.push_back(r);
  }
  for (const int total : {300, 1000})
    if (total < longit) {
      SolverRun r = narain_long(total);
      r.label = "narain_" + std::to_string(total);
      runs.push_back(r);
    }
}

std::vector<Case> all_cases(const BenchOptions& opt) {
  const bool q = opt.quick;
  std::vector<Case> cs;
  auto add = [&](Case c) { cs.push_back(std::move(c)); };
  const int fx = q ? 16 : 80, fy = q ? 12 : 60;  // 9,600 triangles (quick: 384)
  const int longit = q ? 500 : 3000;
  for (auto [lo, hi, tag] : {std::tuple{0.99, 1.01, "099"}, std::tuple{0.9, 1.1, "090"}}) {
    Case c;
    c.name = std::string("fig4_") + tag;
    c.description = "Fig. 4: a unit sheet of " + std::to_string(2 * fx * fy) +
                    " triangles stretched to twice its length and compressed to half its height";
    c.limits = {lo, hi};
    c.build = [=, lo = lo, hi = hi] {
      return sheet_problem(fx, fy, 1.0, 1.0, 2.0, 0.5, lo, hi);
    };  // clang 14: no bindings in [=]
    c.runs = {ipm_run(), narain_arcsim(), narain_long(longit)};
    if (opt.sdpa_everywhere) c.runs.push_back(sdpa_run());
    add_sweep(c.runs, longit);
    add(c);
  }
  {
    const int nx = q ? 16 : 60, ny = q ? 8 : 30;
    Case c;
    c.name = "fig2";
    c.description = "Fig. 2: a 2x1 sheet of " + std::to_string(2 * nx * ny) +
                    " triangles compressed lengthwise to half, limits [0.99, 1.01]: where flips show";
    c.limits = {0.99, 1.01};
    c.build = [=] { return sheet_problem(nx, ny, 2.0, 1.0, 0.5, 1.0, 0.99, 1.01); };
    c.runs = {ipm_run(), narain_arcsim(), narain_long(longit)};
    if (opt.sdpa_everywhere) c.runs.push_back(sdpa_run());
    add_sweep(c.runs, longit);
    add(c);
  }
  {
    const int nx = q ? 10 : 20, n = q ? 2 : 4;
    Case c;
    c.name = "fig6";
    c.description = "Fig. 6: a 1 x 0.2 x 0.2 tetrahedral bar (" + std::to_string(6 * nx * n * n) +
                    " tets) stretched 2x in length and compressed 0.5 in height, limits [0.95, 1.05]";
    c.limits = {0.95, 1.05};
    c.build = [=] { return bar_problem(nx, n, n, 0.95, 1.05); };
    c.runs = {ipm_run(), narain_arcsim(), narain_long(longit)};
    if (opt.sdpa_everywhere) c.runs.push_back(sdpa_run());
    add_sweep(c.runs, longit);
    add(c);
  }
  {
    const int n = q ? 10 : 32;  // 2,048 triangles
    Case c;
    c.name = "three_solvers";
    c.description = "Fig. 4's set-up on a sheet of " + std::to_string(2 * n * n) +
                    " triangles, limits [0.99, 1.01], all three solvers (ipm and sdpa with one frame round: the same "
                    "convex problem)";
    c.limits = {0.99, 1.01};
    c.build = [=] { return sheet_problem(n, n, 1.0, 1.0, 2.0, 0.5, 0.99, 1.01); };
    c.runs = {ipm_run(1), sdpa_run(), narain_arcsim(), narain_long(longit)};
    c.runs[1].settings.max_rounds = 1;
    add_sweep(c.runs, longit);
    add(c);
  }
  const std::vector<int> sizes = q ? std::vector<int>{8, 16} : std::vector<int>{32, 64, 128, 256};
  for (int n : sizes) {
    Case c;
    c.name = "scale_" + std::to_string(2 * n * n);
    c.description =
        "scaling: Fig. 4's set-up at [0.99, 1.01] on " + std::to_string(2 * n * n) + " triangles, ipm, one frame round";
    c.limits = {0.99, 1.01};
    c.build = [=] { return sheet_problem(n, n, 1.0, 1.0, 2.0, 0.5, 0.99, 1.01); };
    c.runs = {ipm_run(1)};
    add(c);
  }
  if (!opt.cases.empty()) {
    std::vector<Case> keep;
    for (auto& c : cs)
      if (std::find(opt.cases.begin(), opt.cases.end(), c.name) != opt.cases.end()) keep.push_back(c);
    return keep;
  }
  return cs;
}

}  // namespace

std::vector<std::string> strain_case_names(bool quick) {
  BenchOptions all;
  all.quick = quick;
  std::vector<std::string> names;
  for (const auto& c : all_cases(all)) names.push_back(c.name);
  for (const auto& c : dynamic_cases(quick)) names.push_back(c.name);
  return names;
}

std::string machine_description() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads, " +
         std::to_string(omp_get_max_threads()) + " OpenMP threads";
}

namespace {

// Issue 19's accuracy target: violation and relative gap to the reference both at most this.
constexpr double kAccuracy = 1e-6;

// First trace time at which the violation and the gap to the reference are at most kAccuracy and
// nothing is flipped (null when never, or when there is no reference).
template <class Gap>
nlohmann::json time_to_accuracy(const std::vector<TracePoint>& tr, const Gap& rel_gap) {
  for (const auto& t : tr)
    if (t.max_violation <= kAccuracy && t.flipped == 0 && rel_gap(t.objective) <= kAccuracy) return t.wall_s;
  return nullptr;
}

// First trace time at which the violation is at most v and nothing is flipped.
nlohmann::json time_to(const std::vector<TracePoint>& tr, double v) {
  for (const auto& t : tr)
    if (t.max_violation <= v && t.flipped == 0) return t.wall_s;
  return nullptr;
}

}  // namespace

// One function: the cases, their runs and the JSON, CSV and table of each are written in one pass
// over the cases, so each result is written as soon as it exists (a long bench leaves what it did).
int bench_strain(const BenchOptions& opt) {
  std::vector<Case> cases;
  try {
    cases = all_cases(opt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taut bench strain: %s\n", e.what());
    return 2;
  }
  {
    BenchOptions all = opt;
    all.cases.clear();
    std::vector<std::string> names;
    for (const auto& c : all_cases(all)) names.push_back(c.name);
    for (const auto& c : dynamic_cases(opt.quick)) names.push_back(c.name);
    for (const auto& want : opt.cases)
      if (std::find(names.begin(), names.end(), want) == names.end()) {
        std::string known;
        for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
        std::fprintf(stderr, "taut bench strain: --case %s: no such case (known: %s)\n", want.c_str(), known.c_str());
        return 2;
      }
  }
  std::error_code ec;
  fs::create_directories(fs::path(opt.out) / "traces", ec);
  if (ec) {
    std::fprintf(stderr, "taut bench strain: %s: %s\n", opt.out.c_str(), ec.message().c_str());
    return 2;
  }
  nlohmann::json out = {
      {"bench", "strain"}, {"provenance", provenance()}, {"machine", machine_description()}, {"quick", opt.quick}};
  out["cases"] = nlohmann::json::array();
  bool failed = false;
  std::vector<std::pair<double, double>> scaling;  // (elements, wall_s)
  for (const Case& c : cases) {
    ProjectionProblem base = c.build();
    std::fprintf(stderr, "%s: %zu elements, %d points\n", c.name.c_str(), base.elements.size(), base.num_points());
    struct Done {
      SolverRun run;
      SolveReport rep;
      std::optional<ProjectionProblem> kept;  // the defaults' last convex problem (own_problem below)
    };
    std::vector<Done> done;
    // One untimed solve by the case's ipm run first. A process's first solve of a size touches its
    // memory for the first time: glibc serves large blocks by mmap until a free raises its
    // threshold, so that solve pays the page faults (2,048 triangles: 0.122 s to violation and gap
    // 1e-6 as the first solve of the process, 0.069 s after another case; SDPA 7 s either way).
    // Every contender is then timed on memory the process holds, as a simulation's steps after
    // its first are; bench.json keeps the warm-up's time (`warm_up_s`).
    double warm_up_s = 0;
    for (const SolverRun& r : c.runs)
      if (r.label == "ipm") {
        ProjectionProblem p = base;
        auto solver = make_solver(r.solver, r.settings);
        Points x;
        warm_up_s = project(p, *solver, r.settings, x).wall_s;
        std::fprintf(stderr, "  warm-up        (ipm, not counted)  %8.3f s\n", warm_up_s);
        break;
      }
    for (const SolverRun& r : c.runs) {
      ProjectionProblem p = base;
      auto solver = make_solver(r.solver, r.settings);
      Points x;
      // the default ipm and sdpa runs keep the problem of their kept round
      std::optional<ProjectionProblem> kept;
      if (r.label == r.solver && r.solver != "narain") kept.emplace();
      SolveReport rep = project(p, *solver, r.settings, x, kept ? &*kept : nullptr);
      std::fprintf(stderr, "  %-14s %-17s %8.3f s  %5d it  %2d rounds  violation %.2e  flipped %d  objective %.9g\n",
                   r.label.c_str(), to_string(rep.status), rep.wall_s, rep.iterations, rep.rounds, rep.max_violation,
                   rep.flipped, rep.objective);
      if (r.solver != "narain" && rep.status != SolveStatus::Optimal) failed = true;
      done.push_back({r, std::move(rep), std::move(kept)});
    }
    // Independent references (issue 19): the same problem solved tighter by ipm and, up to
    // kSdpaReferenceElements, by SDPA, with the rounds of the case's ipm run. Each result's gap is
    // measured against the other solver's reference (ipm's and narain's against SDPA's where it
    // exists), never its own, and only down to that reference's certified relative gap.
    int rounds = 1;
    for (const auto& d : done)
      if (d.run.solver == "ipm") rounds = d.run.settings.max_rounds;
    struct Reference {
      std::string solver;
      SolveReport rep;
      double accuracy = 0;  // certified: the final relative duality gap the solver reports
      bool usable = false;  // optimal, within the limits, nothing flipped
    };
    std::vector<Reference> refs;
    auto reference = [&](const std::string& solver, double tol) {
      SolverSettings st;
      st.tolerance = tol;
      st.max_iterations = 300;
      st.max_rounds = rounds;
      st.round_solve_tolerance = tol;  // every round solved in full: the rounds' path taken exactly
      ProjectionProblem p = base;
      auto sv = make_solver(solver, st);
      Points x;
      Reference r{solver, project(p, *sv, st, x)};
      r.accuracy = r.rep.trace.empty() ? 1.0 : std::max(r.rep.trace.back().gap, 1e-16);
      r.usable = r.rep.status == SolveStatus::Optimal && r.rep.max_violation <= 1e-6 && r.rep.flipped == 0;
      std::fprintf(stderr, "  reference %-5s %-17s %8.3f s  objective %.12g  certified gap %.1e\n", solver.c_str(),
                   to_string(r.rep.status), r.rep.wall_s, r.rep.objective, r.accuracy);
      refs.push_back(std::move(r));
    };
    reference("ipm", kIpmReferenceTolerance);
    if (base.elements.size() <= kSdpaReferenceElements) reference("sdpa", 1e-8);
    auto ref_for = [&](const std::string& solver) -> const Reference* {
      // the other family's reference where it is usable; ipm's own tighter solve only where SDPA's
      // is missing (too large) or unusable, and the result says so
      const std::string other = solver == "sdpa" ? "ipm" : "sdpa";
      for (const auto& r : refs)
        if (r.solver == other && r.usable) return &r;
      for (const auto& r : refs)
        if (r.usable && r.solver != solver) return &r;
      for (const auto& r : refs)
        if (r.usable) return &r;
      return nullptr;
    };
    nlohmann::json jrefs = nlohmann::json::array();
    for (const auto& r : refs)
      jrefs.push_back(
          {{"solver", r.solver},
           {"status", to_string(r.rep.status)},
           {"usable", r.usable},
           {"settings", {{"tolerance", r.solver == "ipm" ? kIpmReferenceTolerance : 1e-8}, {"max_rounds", rounds}}},
           {"objective", number_or_null(r.rep.objective)},
           {"max_violation", number_or_null(r.rep.max_violation)},
           {"flipped", r.rep.flipped},
           {"certified_gap", number_or_null(r.accuracy)},
           {"primal_residual", r.rep.trace.empty() ? nullptr : number_or_null(r.rep.trace.back().primal_residual)},
           {"dual_residual", r.rep.trace.empty() ? nullptr : number_or_null(r.rep.trace.back().dual_residual)},
           {"wall_s", r.rep.wall_s},
           {"message", r.rep.message}});
    nlohmann::json agreement = nullptr;
    if (refs.size() == 2 && refs[0].usable && refs[1].usable && refs[1].rep.objective > 0)
      agreement = std::abs(refs[0].rep.objective - refs[1].rep.objective) / refs[1].rep.objective;
    // Each default's own last convex problem (the frames of its kept round), solved again as it is
    // by the other solver: the gap to that is the solver's accuracy alone, apart from the path its
    // rounds took (on a target that must buckle, different paths end at different stationary
    // points; BENCHMARKS.md, Fig. 2). SDPA only up to kSdpaReferenceElements, else ipm itself at
    // its reference tolerance, and the result says so.
    std::map<std::string, nlohmann::json> own_problem;
    for (const auto& d : done) {
      if (!d.kept || d.rep.status != SolveStatus::Optimal) continue;
      const bool sdpa_fits = base.elements.size() <= kSdpaReferenceElements;
      const std::string other = d.run.solver == "sdpa" || !sdpa_fits ? "ipm" : "sdpa";
      SolverSettings st;
      st.tolerance = other == "ipm" ? kIpmReferenceTolerance : 1e-8;
      st.max_iterations = 300;
      st.max_rounds = 1;
      auto sv = make_solver(other, st);
      ProjectionProblem q = *d.kept;
      Points xq = q.target;
      const SolveReport rr = sv->solve(q, xq, false);
      const double certified = rr.trace.empty() ? 1.0 : std::max(rr.trace.back().gap, 1e-16);
      const bool usable = rr.status == SolveStatus::Optimal && rr.objective > 0;
      const double gap = usable ? std::max(std::abs(d.rep.objective - rr.objective) / rr.objective, certified)
                                : std::numeric_limits<double>::quiet_NaN();
      std::fprintf(stderr, "  %-14s its own last problem by %-5s %-10s %8.3f s  objective %.12g  gap %.1e\n",
                   d.run.label.c_str(), other.c_str(), to_string(rr.status), rr.wall_s, rr.objective, gap);
      own_problem[d.run.label] = {{"reference", other},
                                  {"reference_is_own_solver", other == d.run.solver},
                                  {"status", to_string(rr.status)},
                                  {"objective", number_or_null(rr.objective)},
                                  {"certified_gap", number_or_null(certified)},
                                  {"rel_gap", number_or_null(gap)},
                                  {"wall_s", rr.wall_s}};
    }
    nlohmann::json jc = {{"case", c.name},
                         {"description", c.description},
                         {"elements", base.elements.size()},
                         {"points", base.num_points()},
                         {"limits", {c.limits[0], c.limits[1]}},
                         {"references", jrefs},
                         {"reference_agreement", agreement},
                         {"warm_up_s", warm_up_s}};
    jc["results"] = nlohmann::json::array();
    for (const auto& d : done) {
      const Reference* ref = ref_for(d.run.solver);
      const double best = ref ? ref->rep.objective : std::numeric_limits<double>::quiet_NaN();
      // with frame rounds the two references may end on different linearisations; their
      // disagreement then bounds what either can resolve, as their certified gaps do
      const double floor = ref ? std::max(ref->accuracy, agreement.is_number() ? agreement.get<double>() : 0.0) : 1.0;
      // below the reference's certified accuracy a gap measures the reference, not the solver
      auto rel_gap = [&](double objective) {
        return ref && best > 0 ? std::max(std::abs(objective - best) / best, floor)
                               : std::numeric_limits<double>::quiet_NaN();
      };
      const std::string csv = "traces/" + c.name + "_" + d.run.label + ".csv";
      {
        std::ostringstream f;
        f << "wall_s,max_violation,flipped,objective,rel_gap,primal_residual,dual_residual,gap,round\n";
        char buf[256];
        for (const auto& t : d.rep.trace) {
          const double rg = rel_gap(t.objective);
          std::snprintf(buf, sizeof buf, "%.6f,%.6e,%d,%.12e,%.6e,%.6e,%.6e,%.6e,%d\n", t.wall_s, t.max_violation,
                        t.flipped, t.objective, rg, t.primal_residual, t.dual_residual, t.gap, t.round);
          f << buf;
        }
        try {
          write_file_atomically((fs::path(opt.out) / csv).string(), f.str());
        } catch (const std::runtime_error& e) {
          std::fprintf(stderr, "taut bench strain: %s\n", e.what());
          return 1;
        }
      }
      nlohmann::json settings = {{"tolerance", d.run.settings.tolerance},
                                 {"max_iterations", d.run.settings.max_iterations},
                                 {"max_rounds", d.run.settings.max_rounds}};
      if (d.run.solver == "narain") settings["inner_iterations"] = d.run.settings.narain_inner;
      if (d.run.solver == "ipm")
        settings["round_solve_tolerance"] =
            std::max(d.run.settings.round_solve_tolerance, d.run.settings.tolerance);  // (as project() reads it)
      const double tgt = d.run.solver == "narain" ? 1e-3 : c.target_violation;
      jc["results"].push_back(
          {{"solver", d.run.solver},
           {"label", d.run.label},
           {"note", d.run.note},
           {"settings", settings},
           {"status", to_string(d.rep.status)},
           {"message", d.rep.message},
           {"wall_s", d.rep.wall_s},
           {"iterations", d.rep.iterations},
           {"rounds", d.rep.rounds},
           {"max_violation", number_or_null(d.rep.max_violation)},
           {"flipped", d.rep.flipped},
           {"objective", number_or_null(d.rep.objective)},
           {"reference", ref ? nlohmann::json(ref->solver) : nlohmann::json(nullptr)},
           {"reference_is_own_solver", ref && ref->solver == d.run.solver},
           {"rel_gap", number_or_null(rel_gap(d.rep.objective))},
           {"rel_gap_floor", number_or_null(floor)},
           {"time_to_target", {{"max_violation", tgt}, {"wall_s", time_to(d.rep.trace, tgt)}}},
           {"time_to_accuracy",
            {{"max_violation", kAccuracy}, {"rel_gap", kAccuracy}, {"wall_s", time_to_accuracy(d.rep.trace, rel_gap)}}},
           {"own_problem", own_problem.count(d.run.label) ? own_problem[d.run.label] : nlohmann::json(nullptr)},
           {"trace_csv", csv}});
    }
    // SDPA has no per-iteration callback: its curve is one run per iteration cap, until a capped
    // run is optimal (each point a whole run; the plot says so). The caps grow by about sqrt(2)
    // (1, 2, 3, 4, 6, 8, 11, 16, ...): every cap would cost the square of SDPA's iterations in all (25
    // minutes on fig4 with --sdpa-everywhere), these about 3.4 times one run.
    for (const auto& d : done) {
      if (d.run.solver != "sdpa") continue;
      const Reference* ref = ref_for("sdpa");
      nlohmann::json pts = nlohmann::json::array();
      const int last = std::max(1, d.rep.iterations);
      for (int cap = 1;; cap = std::min(last, std::max(cap + 1, int(std::lround(cap * std::sqrt(2.0)))))) {
        SolverSettings st = d.run.settings;
        st.max_iterations = cap;
        ProjectionProblem p = base;
        auto sv = make_solver("sdpa", st);
        Points x;
        const SolveReport rep = project(p, *sv, st, x);
        const double g =
            ref && ref->rep.objective > 0
                ? std::max(std::abs(rep.objective - ref->rep.objective) / ref->rep.objective, ref->accuracy)
                : std::numeric_limits<double>::quiet_NaN();
        pts.push_back({{"cap", cap},
                       {"status", to_string(rep.status)},
                       {"wall_s", rep.wall_s},
                       {"max_violation", number_or_null(rep.max_violation)},
                       {"flipped", rep.flipped},
                       {"rel_gap", number_or_null(g)}});
        if (rep.status == SolveStatus::Optimal || cap >= last) break;
      }
      std::fprintf(stderr, "  sdpa capped at 1..%zu iterations: one run per cap\n", pts.size());
      jc["sdpa_capped"] = {{"note", "one SDPA run per iteration cap (SDPA has no per-iteration callback)"},
                           {"reference", ref ? nlohmann::json(ref->solver) : nlohmann::json(nullptr)},
                           {"points", pts}};
    }
    {
      // Pareto front of final error (the larger of violation and gap to the reference) against
      // wall time, over the settings with nothing flipped; is the default (label "ipm") on it?
      struct P {
        std::string label;
        double t, e;
      };
      // one floor for all: the gaps of different solvers are resolved to different references'
      // accuracies, and a difference below the coarser one decides nothing
      double floor = 0;
      for (const auto& r : jc["results"])
        if (r["rel_gap_floor"].is_number()) floor = std::max(floor, r["rel_gap_floor"].get<double>());
      std::vector<P> ps;
      for (const auto& r : jc["results"]) {
        if (r["flipped"].get<int>() != 0 || !r["rel_gap"].is_number() || !r["max_violation"].is_number()) continue;
        ps.push_back({r["label"], r["wall_s"].get<double>(),
                      std::max({r["max_violation"].get<double>(), r["rel_gap"].get<double>(), floor})});
      }
      nlohmann::json front = nlohmann::json::array();
      for (const auto& a : ps) {
        bool dominated = false;
        for (const auto& b : ps)
          if (&a != &b && b.t <= a.t && b.e <= a.e && (b.t < a.t || b.e < a.e)) dominated = true;
        if (!dominated) front.push_back(a.label);
      }
      const bool on = std::find(front.begin(), front.end(), nlohmann::json("ipm")) != front.end();
      jc["pareto_front"] = front;
      jc["default_on_front"] = on;
      if (!on) std::fprintf(stderr, "  note: the default (ipm) is not on this case's Pareto front\n");
    }
    {
      // ipm's lead over SDPA to the same accuracy, where both ran in this case
      nlohmann::json ti = nullptr, ts = nullptr;
      for (const auto& r : jc["results"]) {
        if (r["label"] == "ipm") ti = r["time_to_accuracy"]["wall_s"];
        if (r["label"] == "sdpa") ts = r["time_to_accuracy"]["wall_s"];
      }
      if (ti.is_number() && ts.is_number() && ti.get<double>() > 0) {
        jc["sdpa_over_ipm_to_accuracy"] = ts.get<double>() / ti.get<double>();
        std::fprintf(stderr, "  to violation and gap 1e-6: ipm %.3f s, sdpa %.3f s (%.1fx)\n", ti.get<double>(),
                     ts.get<double>(), ts.get<double>() / ti.get<double>());
      }
    }
    if (c.name.rfind("scale_", 0) == 0 && !done.empty())
      scaling.emplace_back(double(base.elements.size()), done[0].rep.wall_s);
    out["cases"].push_back(jc);
  }
  // dynamic cases: simulations whose strain stage is timed step by step (bench_dynamic.cpp)
  out["dynamic"] = nlohmann::json::array();
  for (const DynamicCase& c : dynamic_cases(opt.quick)) {
    if (!opt.cases.empty() && std::find(opt.cases.begin(), opt.cases.end(), c.name) == opt.cases.end()) continue;
    std::fprintf(stderr, "%s: %s, %d steps in local, global and auto mode\n", c.name.c_str(), c.description.c_str(),
                 c.steps);
    try {
      out["dynamic"].push_back(run_dynamic_case(c, opt.out, opt.repeats, failed));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "taut bench strain: %s\n", e.what());
      return 1;
    }
    const auto& jc = out["dynamic"].back();
    std::fprintf(stderr, "  auto's median over the better of local and global: %.2f\n",
                 jc["auto_over_best"].get<double>());
    // what has been measured so far is kept, whatever comes next
    try {
      write_json((fs::path(opt.out) / "bench.json").string(), out);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "taut bench strain: %s\n", e.what());
      return 1;
    }
  }
  if (scaling.size() >= 2) {
    // least-squares slope of log(wall) against log(elements)
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (auto [n, t] : scaling) {
      const double lx = std::log(n), ly = std::log(t);
      sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
    }
    const double k = double(scaling.size());
    const double slope = (k * sxy - sx * sy) / (k * sxx - sx * sx);
    nlohmann::json js = {{"solver", "ipm"},
                         {"exponent", slope},
                         {"elements", nlohmann::json::array()},
                         {"wall_s", nlohmann::json::array()}};
    for (auto [n, t] : scaling) {
      js["elements"].push_back(n);
      js["wall_s"].push_back(t);
    }
    out["scaling"] = js;
    std::fprintf(stderr, "scaling: ipm wall time grows as n^%.2f\n", slope);
  }
  try {
    write_json((fs::path(opt.out) / "bench.json").string(), out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taut bench strain: %s\n", e.what());
    return 1;
  }
  if (opt.plots && run_plot_script("taut bench strain", opt.out, "plot_bench.py", kPlotScript) != 0) return 1;
  std::printf("%s\n", (fs::path(opt.out) / "bench.json").c_str());
  return failed ? 1 : 0;
}

}  // namespace taut
