#include "app/ccd_queries.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

#include "app/bench.hpp"
#include "app/provenance.hpp"
#include "app/report.hpp"
#include "app/util.hpp"
#include "engine/collision/ccd.hpp"

namespace taut {

namespace {

struct Query {
  std::array<Vec3, 4> x0, x1;
  bool label;
  std::string file;
  int index;
};

struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// "num" with strtod, the whole field consumed; the data's numerators and power-of-two denominators make
// num/den exact (FORMAT.txt)
double parse_part(const std::string& s, const std::string& where) {
  if (s.empty()) throw BadInput(where + ": empty field");
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (*end != '\0' || s.find_first_not_of("+-0123456789") != std::string::npos)
    throw BadInput(where + ": '" + s + "' is not an integer");
  return v;
}

void read_file(const std::filesystem::path& path, std::vector<Query>& out) {
  std::ifstream in(path);
  if (!in) throw BadInput(path.string() + ": cannot read");
  std::string line;
  int lineno = 0, row = 0, first = int(out.size());
  Query q;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::string where = path.string() + ":" + std::to_string(lineno);
    std::vector<std::string> f;
    size_t start = 0;
    for (;;) {
      size_t c = line.find(',', start);
      f.push_back(line.substr(start, c == std::string::npos ? std::string::npos : c - start));
      if (c == std::string::npos) break;
      start = c + 1;
    }
    if (f.size() != 7) throw BadInput(where + ": expected 7 comma-separated integers, got " + std::to_string(f.size()));
    Vec3 x;
    for (int k = 0; k < 3; ++k) {
      double den = parse_part(f[2 * k + 1], where);
      if (!(den > 0)) throw BadInput(where + ": denominator '" + f[2 * k + 1] + "' is not positive");
      x[k] = parse_part(f[2 * k], where) / den;
    }
    if (f[6] != "0" && f[6] != "1") throw BadInput(where + ": label '" + f[6] + "' is not 0 or 1");
    bool label = f[6] == "1";
    if (row == 0) {
      q.label = label;
      q.file = path.string();
      q.index = int(out.size()) - first;
    } else if (label != q.label) {
      throw BadInput(where + ": label differs from the query's first row");
    }
    (row < 4 ? q.x0 : q.x1)[row % 4] = x;
    if (++row == 8) {
      out.push_back(q);
      row = 0;
    }
  }
  if (row != 0)
    throw BadInput(path.string() + ":" + std::to_string(lineno) + ": a query of " + std::to_string(row) +
                   " rows (queries have 8)");
}

struct Tally {
  long queries = 0, positives = 0, false_negatives = 0, false_positives = 0;
  long box_limit = 0;  // queries that gave up (a reported contact) at CcdOptions::max_boxes
  double boxes = 0;
  std::vector<double> ns;
  void add(const Tally& o) {
    queries += o.queries;
    positives += o.positives;
    false_negatives += o.false_negatives;
    false_positives += o.false_positives;
    box_limit += o.box_limit;
    boxes += o.boxes;
    ns.insert(ns.end(), o.ns.begin(), o.ns.end());
  }
  double mean() const {
    double s = 0;
    for (double v : ns) s += v;
    return ns.empty() ? 0 : s / double(ns.size());
  }
  double median() const { return taut::median(ns); }
  double fp_rate() const {
    long neg = queries - positives;
    return neg ? double(false_positives) / double(neg) : 0;
  }
  nlohmann::json json() {
    return {{"queries", queries},
            {"positives", positives},
            {"false_negatives", false_negatives},
            {"false_positives", false_positives},
            {"false_positive_rate", fp_rate()},
            {"ns_per_query", mean()},
            {"median_ns_per_query", median()},
            {"boxes_per_query", queries ? boxes / double(queries) : 0},
            {"box_limit_hits", box_limit}};
  }
};

}  // namespace

int check_query_file(const std::string& path, bool edge_edge) {
  std::vector<Query> queries;
  read_file(path, queries);
  int hits = 0;
  for (const Query& q : queries) hits += (edge_edge ? edge_edge_ccd : vertex_face_ccd)(q.x0, q.x1, CcdOptions{}).hit;
  return hits;
}

int ccd_queries_command(const CcdQueriesOptions& opt) {
  namespace fs = std::filesystem;
  const char* kinds[2] = {"vertex-face", "edge-edge"};
  std::vector<Query> queries[2];
  try {
    if (!fs::is_directory(opt.dir)) throw BadInput(opt.dir + ": not a directory");
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(opt.dir))
      if (e.is_regular_file() && e.path().extension() == ".csv") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& p : files) {
      std::string kind = p.parent_path().filename().string();
      for (int k = 0; k < 2; ++k)
        if (kind == kinds[k]) read_file(p, queries[k]);
    }
    if (queries[0].empty() && queries[1].empty()) throw BadInput(opt.dir + ": no <scene>/<kind>/*.csv query files");
  } catch (const BadInput& e) {
    std::fprintf(stderr, "taut ccd-queries: %s\n", e.what());
    return 2;
  } catch (const fs::filesystem_error& e) {
    std::fprintf(stderr, "taut ccd-queries: %s\n", e.what());
    return 2;
  }

  CcdOptions copt;
  copt.thickness = opt.thickness;
  copt.tolerance = opt.tolerance;
  Tally tally[2];
  using clock = std::chrono::steady_clock;
  for (int k = 0; k < 2; ++k) {
    auto fn = k == 0 ? vertex_face_ccd : edge_edge_ccd;
    for (int pass = 0; pass < std::max(opt.repeat, 1); ++pass)
      for (const Query& q : queries[k]) {
        auto t0 = clock::now();
        CcdResult r = fn(q.x0, q.x1, copt);
        auto t1 = clock::now();
        tally[k].ns.push_back(double(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count()));
        if (pass > 0) continue;
        ++tally[k].queries;
        tally[k].positives += q.label;
        tally[k].boxes += double(r.boxes);
        tally[k].box_limit += r.boxes >= copt.max_boxes;
        if (q.label && !r.hit) {
          ++tally[k].false_negatives;
          std::fprintf(stderr, "false negative: %s query %d (%s)\n", q.file.c_str(), q.index, kinds[k]);
        }
        if (!q.label && r.hit) {
          ++tally[k].false_positives;
          if (opt.verbose)
            std::fprintf(stderr, "false positive: %s query %d (%s): t %.17g after %ld boxes\n", q.file.c_str(), q.index,
                         kinds[k], r.t, r.boxes);
        }
      }
  }
  Tally total;
  for (auto& t : tally) total.add(t);

  nlohmann::json j = {{"total", total.json()},
                      {"by_kind", {{kinds[0], tally[0].json()}, {kinds[1], tally[1].json()}}},
                      {"thickness", opt.thickness},
                      {"tolerance", opt.tolerance}};
  if (!opt.out.empty()) {  // a bench cell's output (taut bench all)
    nlohmann::json b = j;
    b["bench"] = "ccd";
    b["data"] = opt.dir;
    b["provenance"] = provenance();
    b["machine"] = machine_description();
    try {
      std::filesystem::create_directories(opt.out);
      write_json((std::filesystem::path(opt.out) / "bench.json").string(), b);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "taut ccd-queries: %s: %s\n", opt.out.c_str(), e.what());
      return 2;
    }
  }
  if (opt.json) {
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%-12s %8s %9s %6s %6s %8s %12s %12s\n", "kind", "queries", "positives", "FN", "FP", "FP rate",
                "mean ns", "median ns");
    auto row = [](const char* name, Tally& t) {
      std::printf("%-12s %8ld %9ld %6ld %6ld %7.2f%% %12.0f %12.0f\n", name, t.queries, t.positives, t.false_negatives,
                  t.false_positives, 100 * t.fp_rate(), t.mean(), t.median());
    };
    row(kinds[0], tally[0]);
    row(kinds[1], tally[1]);
    row("total", total);
  }
  return total.false_negatives ? 1 : 0;
}

}  // namespace taut
