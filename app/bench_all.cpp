// `taut bench all` and `taut bench collect` (issue 19, parts 4, 5 and 7): every bench as cells of
// one command each, run here one after the other or listed for other machines, and merged into
// one summary whose times are only ever set beside times of the same machine.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "app/bench.hpp"
#include "app/plot_stability_script.hpp"
#include "app/report.hpp"
#include "app/util.hpp"

extern char** environ;

namespace taut {

namespace fs = std::filesystem;

namespace {

struct Cell {
  std::string name;               // also its folder under DIR/cells/
  std::vector<std::string> args;  // after the program
};

std::string folder_name(std::string s) {
  std::replace(s.begin(), s.end(), '/', '_');  // "dt_1/4" names no folder
  return s;
}

// Where the labelled CCD queries are: --data, else $TAUT_TEST_DATA/ccd-queries, else the sibling
// checkout's ../shared/data/ccd-queries (as the tests look for them).
std::string ccd_data(const BenchAllOptions& opt) {
  if (!opt.data.empty()) return opt.data;
  if (const char* d = std::getenv("TAUT_TEST_DATA")) return (fs::path(d) / "ccd-queries").string();
  return "../shared/data/ccd-queries";
}

std::vector<Cell> all_cells(const BenchAllOptions& opt, const fs::path& cells_dir) {
  std::vector<Cell> out;
  auto add = [&](const std::string& name, std::vector<std::string> args, bool plots_flag) {
    args.push_back("--out");
    args.push_back((cells_dir / folder_name(name)).string());
    if (opt.quick && args[0] == "bench" && args[1] != "render") args.push_back("--quick");
    if (!opt.plots && plots_flag) args.push_back("--no-plots");
    if (opt.threads > 0 && args[0] == "bench") {
      args.push_back("--threads");
      args.push_back(std::to_string(opt.threads));
    }
    out.push_back({name, std::move(args)});
  };
  // strain: a cell per case; the scaling cases together, since their exponent is fitted over all
  std::vector<std::string> scaling = {"bench", "strain"};
  for (const std::string& c : strain_case_names(opt.quick)) {
    if (c.rfind("scale_", 0) == 0) {
      scaling.push_back("--case");
      scaling.push_back(c);
    } else {
      add("strain_" + c, {"bench", "strain", "--case", c}, true);
    }
  }
  if (scaling.size() > 2) add("strain_scaling", scaling, true);
  for (const std::string& s : collision_default_scenes())
    add("collision_" + s, {"bench", "collision", "--scene", s}, true);
  for (const std::string& c : stability_case_names(opt.quick)) {
    std::vector<std::string> args = {"bench", "stability", "--case", c};
    if (!opt.timing_rules) args.push_back("--no-timing-rules");
    add("stability_" + c, args, true);
  }
  add("render", {"bench", "render"}, false);
  const std::string data = ccd_data(opt);
  if (fs::is_directory(data)) add("ccd", {"ccd-queries", fs::absolute(data).lexically_normal().string()}, false);
  return out;
}

std::string command_line(const std::string& program, const std::vector<std::string>& args) {
  std::string s = shell_quote(program);
  for (const std::string& a : args) {
    s += ' ';  // (appended piece by piece: GCC 12 warns falsely on " " + string, -Wrestrict)
    s += shell_quote(a);
  }
  return s;
}

// Runs PROGRAM ARGS with stdout and stderr into LOG; the exit status (128 + signal when killed).
int run_logged(const std::string& program, const std::vector<std::string>& args, const fs::path& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<std::string> all = {program};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, program.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (err != 0) return 127;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return 127;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : 1;
}

// --- collect ---------------------------------------------------------------------------------

// The machine a bench file was measured on, from its provenance.
std::string machine_of(const nlohmann::json& j) {
  if (!j.contains("provenance") || !j["provenance"].contains("machine")) return j.value("machine", "unknown machine");
  const auto& p = j["provenance"];
  const auto& m = p["machine"];
  std::ostringstream s;
  s << m.value("cpu", "?") << " (" << m.value("host", "?") << "), " << m.value("hardware_threads", 0)
    << " hardware threads, " << p.value("threads", 0) << " threads";
  return s.str();
}

// A number, NaN where it is null (non-finite figures are written as null): it breaks any rule.
double dbl(const nlohmann::json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

// A string field, "" where it is missing or null.
std::string text(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "";
}

std::string num(const nlohmann::json& v, const char* fmt = "%.3g") {
  if (v.is_null()) return "-";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_string()) return v.get<std::string>();
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v.get<double>());
  return buf;
}

// A strain result's gap on its own last convex problem, and who solved it again ("-" if not).
std::string own_gap(const nlohmann::json& r) {
  const nlohmann::json own = r.value("own_problem", nlohmann::json());
  if (!own.is_object()) return "-";
  return num(own.value("rel_gap", nlohmann::json())) + " (" + own.value("reference", std::string("?")) + ")";
}

std::string cell_text(std::string s) {  // one Markdown cell: no bars, no line breaks
  for (char& c : s)
    if (c == '|' || c == '\n') c = ' ';
  return s.size() > 160 ? s.substr(0, 157) + "..." : s;
}

std::string csv_field(const std::string& s) {  // RFC 4180: quoted, inner quotes doubled
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

struct Table {
  std::string title;
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows = {};
  std::vector<std::string> row_machines = {};
};

std::string markdown(const Table& t, const std::map<std::string, int>& machine_ids) {
  std::string s = "### " + t.title + "\n\n|";
  for (const auto& c : t.columns) s += " " + c + " |";
  s += " machine |\n|";
  for (size_t i = 0; i <= t.columns.size(); ++i) s += "---|";
  s += "\n";
  for (size_t r = 0; r < t.rows.size(); ++r) {
    s += "|";
    for (const auto& v : t.rows[r]) {
      s += ' ';
      s += cell_text(v);
      s += " |";
    }
    s += " M" + std::to_string(machine_ids.at(t.row_machines[r])) + " |\n";
  }
  return s + "\n";
}

std::string csv(const Table& t) {
  std::string s;
  for (const auto& c : t.columns) s += csv_field(c) + ",";
  s += "\"machine\"\n";
  for (size_t r = 0; r < t.rows.size(); ++r) {
    for (const auto& v : t.rows[r]) s += csv_field(v) + ",";
    s += csv_field(t.row_machines[r]) + "\n";
  }
  return s;
}

// A guard rule broken: which figure, where, what it was and what the rule allows.
struct Broken {
  std::string rule, where, detail;
  std::string why = {};  // a known exception's reason
};

// A known exception: one full-size case whose figure breaks a rule for a reason measured and
// written down (guard.json "known"). It still breaks the rule, and summary.md lists it so; it
// fails the guard only where it is worse than the value recorded with it.
struct Known {
  std::string rule, subject, why;
  double max = 0;
};

struct Guard {
  std::map<std::string, double> max;  // rule id -> largest value allowed
  std::vector<Known> known;
  bool has(const std::string& id) const { return max.count(id) > 0; }
  std::vector<Broken> broken, excepted;
  // `where` names the result (file and case); `subject` the case alone ("fig2 ipm"), which known
  // exceptions name; `full` says whether the result is full-size (known exceptions are of
  // full-size cases: a quick result is held to the rule alone). `floor`: a coarser limit the
  // figure cannot be measured below (a reference's own accuracy).
  void check(const std::string& id, const std::string& where, double value, double floor, const std::string& subject,
             bool full) {
    if (!has(id)) return;
    const double limit = std::max(max.at(id), floor);
    if (value <= limit) return;  // (NaN breaks it)
    const std::string detail = num(value) + " > " + num(limit);
    for (const Known& k : known)
      if (full && k.rule == id && k.subject == subject) {
        if (value <= k.max) {
          excepted.push_back({id, where, detail + " (a known exception, recorded at most " + num(k.max) + ")", k.why});
          return;
        }
        broken.push_back({id, where, detail + ", and above the " + num(k.max) + " recorded as a known exception"});
        return;
      }
    broken.push_back({id, where, detail});
  }
  void require(const std::string& id, const std::string& where, bool ok, const std::string& what) {
    if (has(id) && !ok) broken.push_back({id, where, what});
  }
};

// Reads a guard file: {"rules": [{"id": ..., "max": ..., "why": ...}, ...]}. Throws on bad input.
Guard read_guard(const std::string& path) {
  Guard g;
  if (path.empty()) return g;
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not JSON (" + std::string(e.what()) + ")");
  }
  if (!j.contains("rules") || !j["rules"].is_array()) throw std::runtime_error(path + ": expected {\"rules\": [...]}");
  static const std::set<std::string> known = {"strain_violation",    "strain_flipped",      "strain_reference_gap",
                                              "strain_optimal",      "dynamic_violation",   "dynamic_flipped",
                                              "collision_completed", "collision_remaining", "collision_violation",
                                              "collision_flipped",   "ccd_false_negatives", "stability_pass",
                                              "stability_nonfinite", "cells_exit",          "strain_own_problem_gap"};
  for (size_t k = 0; k < j["rules"].size(); ++k) {
    const auto& r = j["rules"][k];
    const std::string where = path + ": rules[" + std::to_string(k) + "]";
    if (!r.contains("id") || !r["id"].is_string() || !known.count(r["id"].get<std::string>()))
      throw std::runtime_error(where + ".id: expected one of the known rules (docs/bench.md, \"The guard\")");
    if (!r.contains("why") || !r["why"].is_string() || r["why"].get<std::string>().empty())
      throw std::runtime_error(where + ".why: expected the reason for the rule");
    if (!r.contains("max") || !r["max"].is_number()) throw std::runtime_error(where + ".max: expected a number");
    g.max[r["id"].get<std::string>()] = r["max"].get<double>();
  }
  if (j.contains("known")) {
    if (!j["known"].is_array()) throw std::runtime_error(path + ": known: expected an array");
    for (size_t k = 0; k < j["known"].size(); ++k) {
      const auto& r = j["known"][k];
      const std::string where = path + ": known[" + std::to_string(k) + "]";
      // (pass/fail rules have no value to record)
      static const std::set<std::string> valued = {
          "strain_violation",  "strain_flipped",     "strain_reference_gap", "strain_own_problem_gap",
          "dynamic_violation", "dynamic_flipped",    "collision_remaining",  "collision_violation",
          "collision_flipped", "ccd_false_negatives"};
      if (!r.contains("rule") || !r["rule"].is_string() || !g.has(r["rule"].get<std::string>()) ||
          !valued.count(r["rule"].get<std::string>()))
        throw std::runtime_error(where + ".rule: expected the id of one of this file's rules with a value (" +
                                 "not a pass/fail rule such as cells_exit or stability_pass)");
      if (!r.contains("case") || !r["case"].is_string() || r["case"].get<std::string>().empty())
        throw std::runtime_error(where + ".case: expected the case it excepts, e.g. \"fig2 ipm\"");
      if (!r.contains("why") || !r["why"].is_string() || r["why"].get<std::string>().empty())
        throw std::runtime_error(where + ".why: expected the reason, with what was measured");
      if (!r.contains("max") || !r["max"].is_number()) throw std::runtime_error(where + ".max: expected a number");
      g.known.push_back({r["rule"], r["case"], r["why"], r["max"].get<double>()});
    }
  }
  return g;
}

}  // namespace

int bench_collect(const BenchCollectOptions& opt) {
  const char* me = "taut bench collect";
  Guard guard;
  try {
    guard = read_guard(opt.guard);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", me, e.what());
    return 2;
  }
  std::vector<fs::path> files;
  std::vector<nlohmann::json> cell_logs;
  for (const std::string& d : opt.dirs) {
    if (!fs::is_directory(d)) {
      std::fprintf(stderr, "%s: %s: not a directory\n", me, d.c_str());
      return 2;
    }
    for (const auto& e : fs::recursive_directory_iterator(d)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && (name == "bench.json" || name == "stability.json")) files.push_back(e.path());
      if (e.is_regular_file() && name == "cells.json") {
        std::ifstream in(e.path());
        try {
          nlohmann::json j;
          in >> j;
          for (const auto& c : j.at("cells")) cell_logs.push_back(c);
        } catch (const std::exception& ex) {
          std::fprintf(stderr, "%s: %s: %s\n", me, e.path().c_str(), ex.what());
          return 2;
        }
      }
    }
  }
  std::sort(files.begin(), files.end());
  // a merged folder holds its own stability.json: never read it back as input
  const fs::path merged_stability = fs::path(opt.out) / "stability" / "stability.json";
  Table strain{"Strain limiting: static cases (`bench strain`)",
               {"case", "elements", "solver", "status", "max violation", "flipped", "gap to reference", "reference",
                "gap on its own last problem", "to 1e-6 (s)", "wall (s)"}};
  Table dynamic{"Strain limiting: simulations (`bench strain`, dynamic cases)",
                {"case", "mode", "steps", "strain stage median (s)", "ipm iterations median", "max violation",
                 "flipped", "stopped"}};
  Table scaling{"ipm's scaling (`bench strain`, scale cases)", {"elements", "wall (s)", "exponent"}};
  Table collision{
      "Collision handling (`bench collision`)",
      {"scene", "response", "completed", "steps", "collision s/step (median)", "contacts left (max)",
       "strain violation (max)", "flipped (max)", "fail-safe steps", "steps held", "iiz/sdp time", "iiz+sl/sdp time"}};
  Table stability{"Stability matrix (`bench stability`)",
                  {"case", "pass", "steps", "non-finite", "max violation", "flipped", "contacts left",
                   "energy growth (J)", "substeps (max)", "degraded steps", "wall (s)", "message"}};
  Table render{"Rendering (`bench render`)", {"triangles", "frame", "median frame (s)", "renderer"}};
  Table ccd{
      "Continuous collision detection (`ccd-queries`)",
      {"data", "queries", "positives", "false negatives", "false positives", "ns/query (mean)", "ns/query (median)"}};
  nlohmann::json stability_cells = nlohmann::json::array();
  std::map<std::string, std::vector<std::string>> machines;  // machine -> files
  for (const fs::path& f : files) {
    if (fs::weakly_canonical(f) == fs::weakly_canonical(merged_stability)) continue;
    nlohmann::json j;
    try {
      std::ifstream in(f);
      in >> j;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s: not JSON (%s)\n", me, f.c_str(), e.what());
      return 2;
    }
    const std::string bench = j.value("bench", "");
    const std::string machine = machine_of(j);
    machines[machine].push_back(f.string());
    const std::string where = f.string();
    const bool full = !j.value("quick", false);  // (known exceptions are of full-size cases)
    try {
      if (bench == "strain") {
        for (const auto& c : j.at("cases")) {
          const std::string name = c.at("case");
          for (const auto& r : c.at("results")) {
            const std::string label = r.at("label");
            strain.rows.push_back(
                {name, num(c.at("elements"), "%.0f"), label, r.at("status"), num(r.at("max_violation")),
                 num(r.at("flipped"), "%.0f"), num(r.value("rel_gap", nlohmann::json())), text(r, "reference"),
                 own_gap(r),
                 num(r.contains("time_to_accuracy") ? r["time_to_accuracy"].value("wall_s", nlohmann::json())
                                                    : nlohmann::json()),
                 num(r.at("wall_s"))});
            strain.row_machines.push_back(machine);
            // ipm and sdpa promise the limits; narain, the baseline, promises nothing
            const std::string solver = r.at("solver");
            if (solver != "ipm" && solver != "sdpa") continue;
            const std::string at = where + ": " + name + " " + label;
            guard.require("strain_optimal", at, r.at("status") == "optimal",
                          "status " + r.at("status").get<std::string>());
            const std::string subject = name + " " + label;
            guard.check("strain_violation", at, dbl(r.at("max_violation")), 0, subject, full);
            guard.check("strain_flipped", at, dbl(r.at("flipped")), 0, subject, full);
            if ((label == "ipm" || label == "sdpa") && !r.value("rel_gap", nlohmann::json()).is_null()) {
              // the gap can be measured no finer than the reference's own certified accuracy
              const double floor = r.contains("rel_gap_floor") ? dbl(r["rel_gap_floor"]) : 0.0;
              guard.check("strain_reference_gap", at, dbl(r["rel_gap"]), floor, subject, full);
            }
            if (const auto& own = r.value("own_problem", nlohmann::json()); own.is_object()) {
              guard.require("strain_own_problem_gap", at, own.at("status") == "optimal",
                            "its own last problem, solved again by " + own.at("reference").get<std::string>() +
                                ", ended " + own.at("status").get<std::string>());
              if (own.at("rel_gap").is_number())
                guard.check("strain_own_problem_gap", at, dbl(own["rel_gap"]), dbl(own.at("certified_gap")), subject,
                            full);
            }
          }
        }
        for (const auto& c : j.value("dynamic", nlohmann::json::array()))
          for (const auto& r : c.at("runs")) {
            dynamic.rows.push_back({c.at("case"), r.at("mode"), num(r.at("steps_run"), "%.0f"),
                                    num(r.at("strain_s_median")), num(r.at("iterations_median")),
                                    num(r.at("max_violation")), num(r.at("flipped"), "%.0f"), text(r, "stopped")});
            dynamic.row_machines.push_back(machine);
            const std::string subject = c.at("case").get<std::string>() + " " + r.at("mode").get<std::string>();
            const std::string at = where + ": " + subject;
            guard.check("dynamic_violation", at, dbl(r.at("max_violation")), 0, subject, full);
            guard.check("dynamic_flipped", at, dbl(r.at("flipped")), 0, subject, full);
          }
        if (j.contains("scaling")) {
          const auto& s = j["scaling"];
          for (size_t k = 0; k < s.at("elements").size(); ++k) {
            scaling.rows.push_back({num(s["elements"][k], "%.0f"), num(s["wall_s"][k]), num(s.at("exponent"), "%.2f")});
            scaling.row_machines.push_back(machine);
          }
        }
      } else if (bench == "collision") {
        std::map<std::string, double> speedup, speedup_sl;
        for (const auto& c : j.value("comparison", nlohmann::json::array())) {
          if (c.contains("speedup") && c["speedup"].is_number()) speedup[c.at("scene")] = c["speedup"].get<double>();
          if (c.contains("iiz_sl") && c["iiz_sl"]["speedup"].is_number())
            speedup_sl[c.at("scene")] = c["iiz_sl"]["speedup"].get<double>();
        }
        for (const auto& r : j.at("runs")) {
          const std::string scene = r.at("scene"), response = r.at("response");
          collision.rows.push_back(
              {scene, response, num(r.at("completed")), num(r.at("steps"), "%.0f"),
               num(r.value("collision_s_per_step_median", nlohmann::json())), num(r.at("remaining_max"), "%.0f"),
               num(r.at("max_strain_violation")), num(r.at("max_flipped"), "%.0f"), num(r.at("failsafe_steps"), "%.0f"),
               num(r.value("steps_held", nlohmann::json()), "%.0f"),
               response == "sdp" && speedup.count(scene) ? num(speedup[scene], "%.2f") : "-",
               response == "sdp" && speedup_sl.count(scene) ? num(speedup_sl[scene], "%.2f") : "-"});
          collision.row_machines.push_back(machine);
          if (response != "sdp") continue;  // iiz and iiz+sl are baselines: their failures are recorded, not guarded
          const std::string at = where + ": " + scene + " sdp";
          guard.require("collision_completed", at, r.at("completed").get<bool>(),
                        "did not complete: " + text(r, "error"));
          const std::string subject = scene + " sdp";
          guard.check("collision_remaining", at, dbl(r.at("remaining_max")), 0, subject, full);
          guard.check("collision_violation", at, dbl(r.at("max_strain_violation")), 0, subject, full);
          guard.check("collision_flipped", at, dbl(r.at("max_flipped")), 0, subject, full);
        }
      } else if (bench == "stability") {
        for (const auto& c : j.at("cells")) {
          stability.rows.push_back({c.at("case"), num(c.at("pass")), num(c.at("steps"), "%.0f"), num(c.at("nonfinite")),
                                    num(c.at("max_violation")), num(c.at("flipped"), "%.0f"),
                                    num(c.at("remaining"), "%.0f"), num(c.value("energy_growth", nlohmann::json())),
                                    num(c.at("substeps_max"), "%.0f"), num(c.at("degraded_steps"), "%.0f"),
                                    num(c.at("wall_s"), "%.1f"), text(c, "message")});
          stability.row_machines.push_back(machine);
          stability_cells.push_back(c);
          const std::string at = where + ": " + c.at("case").get<std::string>();
          guard.require("stability_pass", at, c.at("pass").get<bool>(), "failed: " + text(c, "message"));
          guard.require("stability_nonfinite", at, !c.at("nonfinite").get<bool>(), "non-finite values");
        }
      } else if (bench == "render") {
        render.rows.push_back(
            {num(j.at("triangles"), "%.0f"),
             std::to_string(j.at("width").get<int>()) + " x " + std::to_string(j.at("height").get<int>()),
             num(j.at("render_s").at("median")), text(j, "renderer")});
        render.row_machines.push_back(machine);
      } else if (bench == "ccd") {
        const auto& t = j.at("total");
        ccd.rows.push_back({text(j, "data"), num(t.at("queries"), "%.0f"), num(t.at("positives"), "%.0f"),
                            num(t.at("false_negatives"), "%.0f"), num(t.at("false_positives"), "%.0f"),
                            num(t.at("ns_per_query"), "%.0f"), num(t.at("median_ns_per_query"), "%.0f")});
        ccd.row_machines.push_back(machine);
        guard.check("ccd_false_negatives", where, dbl(t.at("false_negatives")), 0, "ccd", full);
      } else {
        std::fprintf(stderr, "%s: %s: unknown bench '%s' (left out)\n", me, f.c_str(), bench.c_str());
        machines[machine].pop_back();
      }
    } catch (const nlohmann::json::exception& e) {
      std::fprintf(stderr, "%s: %s: unexpected layout (%s)\n", me, f.c_str(), e.what());
      return 2;
    }
  }
  for (const auto& c : cell_logs)
    guard.require(
        "cells_exit", "cell " + c.value("name", std::string("?")), c.value("exit", 1) == 0,
        "exit status " + std::to_string(c.value("exit", 1)) + " (log " + c.value("log", std::string("?")) + ")");
  if (files.empty()) {
    std::fprintf(stderr, "%s: no bench.json or stability.json under the folders given\n", me);
    return 2;
  }
  std::map<std::string, int> ids;
  for (const auto& [m, f] : machines) ids.emplace(m, int(ids.size()) + 1);
  std::string md = "# Taut benchmarks\n\nCollected by `taut bench collect` from " + std::to_string(files.size()) +
                   " result file(s). Times are comparable only between rows of the same machine; every ratio "
                   "below was computed inside one result file, on one machine.\n\n## Machines\n\n";
  for (const auto& [m, f] : machines)
    md += "- M" + std::to_string(ids[m]) + ": " + m + " (" + std::to_string(f.size()) + " file(s))\n";
  md += "\n## Tables\n\n";
  const std::vector<std::pair<const Table*, std::string>> tables = {{&strain, "strain"},
                                                                    {&dynamic, "strain_dynamic"},
                                                                    {&scaling, "strain_scaling"},
                                                                    {&collision, "collision"},
                                                                    {&stability, "stability"},
                                                                    {&render, "render"},
                                                                    {&ccd, "ccd"}};
  std::error_code ec;
  fs::create_directories(fs::path(opt.out) / "csv", ec);
  if (ec) {
    std::fprintf(stderr, "%s: %s: %s\n", me, opt.out.c_str(), ec.message().c_str());
    return 1;
  }
  nlohmann::json summary = {{"machines", nlohmann::json::object()}, {"tables", nlohmann::json::object()}};
  for (const auto& [m, f] : machines)
    summary["machines"]["M" + std::to_string(ids[m])] = {{"machine", m}, {"files", f}};
  try {
    for (const auto& [t, key] : tables) {
      if (t->rows.empty()) continue;
      md += markdown(*t, ids);
      write_file_atomically((fs::path(opt.out) / "csv" / (key + ".csv")).string(), csv(*t));
      nlohmann::json rows = nlohmann::json::array();
      for (size_t r = 0; r < t->rows.size(); ++r) {
        nlohmann::json row = nlohmann::json::object();
        for (size_t k = 0; k < t->columns.size(); ++k) row[t->columns[k]] = t->rows[r][k];
        row["machine"] = "M" + std::to_string(ids[t->row_machines[r]]);
        rows.push_back(row);
      }
      summary["tables"][key] = rows;
    }
    if (!cell_logs.empty()) {
      md += "## Cells\n\n| cell | exit | wall (s) | command |\n|---|---|---|---|\n";
      for (const auto& c : cell_logs)
        md += "| " + c.value("name", std::string()) + " | " + std::to_string(c.value("exit", -1)) + " | " +
              num(c.value("wall_s", nlohmann::json())) + " | `" + cell_text(c.value("command", std::string())) +
              "` |\n";
      md += "\n";
      summary["cells"] = cell_logs;
    }
    if (!opt.guard.empty()) {
      md += "## Guard (" + opt.guard + ")\n\n";
      if (guard.broken.empty() && guard.excepted.empty()) md += "Every correctness figure is within its rule.\n";
      if (guard.broken.empty() && !guard.excepted.empty())
        md += "Every correctness figure is within its rule or its known exception.\n";
      for (const Broken& b : guard.broken) md += "- **" + b.rule + "** broken at " + b.where + ": " + b.detail + "\n";
      if (!guard.excepted.empty()) {
        md += "\nKnown exceptions (each breaks its rule, for the reason given, by no more than recorded):\n\n";
        for (const Broken& b : guard.excepted)
          md += "- **" + b.rule + "** broken at " + b.where + ": " + b.detail + ". " + b.why + "\n";
      }
      md += "\n";
      summary["guard"] = {
          {"file", opt.guard}, {"broken", nlohmann::json::array()}, {"known_exceptions", nlohmann::json::array()}};
      for (const Broken& b : guard.broken)
        summary["guard"]["broken"].push_back({{"rule", b.rule}, {"where", b.where}, {"detail", b.detail}});
      for (const Broken& b : guard.excepted)
        summary["guard"]["known_exceptions"].push_back(
            {{"rule", b.rule}, {"where", b.where}, {"detail", b.detail}, {"why", b.why}});
    }
    if (!stability_cells.empty()) {
      // the cells of every stability file in one grid
      const fs::path sd = fs::path(opt.out) / "stability";
      fs::create_directories(sd);
      write_json((sd / "stability.json").string(), {{"bench", "stability"}, {"cells", stability_cells}});
      if (opt.plots && run_plot_script(me, sd.string(), "plot_stability.py", kPlotStabilityScript) == 0)
        md += "The stability cells in one grid: [stability/stability.png](stability/stability.png).\n";
    }
    write_json((fs::path(opt.out) / "summary.json").string(), summary);
    write_file_atomically((fs::path(opt.out) / "summary.md").string(), md);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", me, e.what());
    return 1;
  }
  for (const Broken& b : guard.excepted)
    std::fprintf(stderr, "%s: guard rule %s broken at %s: %s; why: summary.md\n", me, b.rule.c_str(), b.where.c_str(),
                 b.detail.c_str());
  for (const Broken& b : guard.broken)
    std::fprintf(stderr, "%s: guard rule %s broken at %s: %s\n", me, b.rule.c_str(), b.where.c_str(), b.detail.c_str());
  std::printf("%s\n", (fs::path(opt.out) / "summary.md").c_str());
  return guard.broken.empty() ? 0 : 1;
}

int bench_all(const BenchAllOptions& opt) {
  const char* me = "taut bench all";
  const fs::path out = opt.out, cells_dir = out / "cells";
  std::error_code ec;
  std::string program = opt.program;
  if (program.empty()) program = fs::read_symlink("/proc/self/exe", ec).string();
  if (program.empty()) {
    std::fprintf(stderr, "%s: cannot tell where this executable is (/proc/self/exe); give --program\n", me);
    return 2;
  }
  if (!opt.guard.empty()) {
    try {
      read_guard(opt.guard);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", me, e.what());
      return 2;
    }
  }
  const std::vector<Cell> cells = all_cells(opt, cells_dir);
  const std::string data = ccd_data(opt);
  if (opt.list) {
    for (const Cell& c : cells) std::printf("%s\n", command_line(program, c.args).c_str());
    if (!fs::is_directory(data))
      std::fprintf(stderr, "%s: no ccd cell: no %s (give --data or set TAUT_TEST_DATA)\n", me, data.c_str());
    return 0;
  }
  // results left in DIR/cells by another run would be collected with this one's
  if (fs::is_directory(cells_dir) && !fs::is_empty(cells_dir, ec)) {
    std::fprintf(stderr, "%s: %s already holds results: give a new --out, or remove it\n", me, cells_dir.c_str());
    return 2;
  }
  fs::create_directories(out / "logs", ec);
  if (ec) {
    std::fprintf(stderr, "%s: %s: %s\n", me, out.c_str(), ec.message().c_str());
    return 2;
  }
  if (!fs::is_directory(data))
    std::fprintf(stderr, "%s: skipped the ccd cell: no %s (give --data or set TAUT_TEST_DATA)\n", me, data.c_str());
  nlohmann::json log = {{"cells", nlohmann::json::array()}};
  bool failed = false;
  const Stopwatch all;
  for (size_t k = 0; k < cells.size(); ++k) {
    const Cell& c = cells[k];
    const fs::path lf = out / "logs" / (folder_name(c.name) + ".log");
    std::fprintf(stderr, "[%zu/%zu] %s ...", k + 1, cells.size(), c.name.c_str());
    std::fflush(stderr);
    const Stopwatch clock;
    const int rc = run_logged(program, c.args, lf);
    const double wall = clock.seconds();
    std::fprintf(stderr, " exit %d, %.1f s%s\n", rc, wall, rc == 0 ? "" : (" (see " + lf.string() + ")").c_str());
    failed = failed || rc != 0;
    log["cells"].push_back({{"name", c.name},
                            {"command", command_line(program, c.args)},
                            {"exit", rc},
                            {"wall_s", wall},
                            {"log", lf.string()}});
    try {
      write_json((cells_dir / "cells.json").string(), log);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", me, e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "%s: %zu cells in %.1f s\n", me, cells.size(), all.seconds());
  BenchCollectOptions co;
  co.dirs = {cells_dir.string()};
  co.out = out.string();
  co.guard = opt.guard;
  co.plots = opt.plots;
  const int rc = bench_collect(co);
  if (rc == 2) return 1;  // our own cells' outputs unreadable: a failure of the run, not bad input
  return failed || rc != 0 ? 1 : 0;
}

}  // namespace taut
