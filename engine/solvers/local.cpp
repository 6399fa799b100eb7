#include "engine/solvers/local.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <numeric>
#include <optional>
#include <unordered_map>

#include "engine/timer.hpp"
#include "engine/union_find.hpp"

namespace taut {
namespace {
// A zone's problem and where its points come from: z's point i is the whole problem's global[i];
// the first nzone are the zone's own (free unless pinned), the rest held. row_ids: p's rows in z.
struct ZoneProblem {
  ProjectionProblem z;
  std::vector<int> global;
  int nzone = 0;
  std::vector<int> row_ids;
};
}  // namespace

// One function: a pass finds seeds, merges and grows zones, solves each and decides whether an
// infeasible one may grow; the zones, their memory and the report are shared by every part.
SolveReport project_local(ProjectionProblem& p, ProjectionSolver& solver, const SolverSettings& s,
                          const LocalSettings& ls, Points& x, int* zones_out, std::vector<char>* zone_memory,
                          LocalOutcome* outcome) {
  const Stopwatch clock;
  auto elapsed = [&] { return clock.seconds(); };
  validate(p);
  const int n = p.num_points();
  const int ne = int(p.elements.size());
  std::vector<std::vector<int>> touching(n);  // point -> elements
  for (int k = 0; k < ne; ++k)
    for (int a : p.elements[k].v) touching[a].push_back(k);
  std::vector<std::vector<int>> rows_of(n);  // point -> rows
  for (int r = 0; r < int(p.rows.size()); ++r)
    for (const auto& t : p.rows[r].terms) rows_of[t.point].push_back(r);
  std::vector<std::vector<int>> metric_of(n);  // point -> metric blocks
  for (int b = 0; b < int(p.metric.size()); ++b)
    for (const int v : p.metric[b].v)
      if (v >= 0) metric_of[v].push_back(b);
  std::vector<char> block_taken(p.metric.size(), 0);

  SolveReport out;
  out.solver = solver.name();
  out.rounds = 0;
  int zones_total = 0;
  x = p.target;
  for (int i = 0; i < n; ++i)
    if (p.fixed[i]) x.row(i) = p.target.row(i);
  const double detect = ls.detect_factor * s.tolerance;
  std::vector<char> in_zone(ne, 0);
  if (zone_memory) std::copy_n(zone_memory->begin(), std::min(zone_memory->size(), in_zone.size()), in_zone.begin());
  LocalOutcome oc;
  auto publish = [&] {  // the outputs besides the report
    oc.zones = zones_total;
    if (zones_out) *zones_out = zones_total;
    if (zone_memory) *zone_memory = in_zone;
    if (outcome) *outcome = oc;
  };
  auto done = [&]() -> SolveReport {
    record_result(out, p, x);
    out.wall_s = elapsed();
    publish();
    return out;
  };
  // auto: the whole problem instead, from the targets; what the local passes spent stays counted
  const double global_work = double(ne) * std::max(1, ls.global_iterations);
  auto project_whole = [&](Points& xo) {
    if (ls.whole_duals && !ls.whole_duals->empty()) solver.restore_duals(*ls.whole_duals);
    const Points* guess = ls.whole_guess && ls.whole_guess->rows() == p.num_points() ? ls.whole_guess : nullptr;
    return project(p, solver, s, xo, nullptr, guess, guess ? &p.target : nullptr);
  };
  auto go_global = [&](std::string why) -> SolveReport {
    SolveReport g = project_whole(x);
    oc.global_iterations = g.iterations;
    g.iterations += out.iterations;
    g.rescued += out.rescued;
    g.numerics += out.numerics;
    g.phases += out.phases;
    g.wall_s = elapsed();
    oc.went_global = true;
    oc.why_global = std::move(why);
    publish();
    return g;
  };
  // A zone's own problem: its elements' points free (unless fixed), the other points its rows
  // touch held at x; `moving_rows` (violated rows) bring their points in as free.
  auto build_zone = [&](const std::vector<int>& elems, const std::vector<int>& moving_rows) {
    ZoneProblem zp;
    ProjectionProblem& z = zp.z;
    std::vector<int>& global = zp.global;
    std::unordered_map<int, int> local;
    auto add_point = [&](int g) {
      if (local.emplace(g, int(global.size())).second) global.push_back(g);
    };
    for (int k : elems)
      for (int a : p.elements[k].v) add_point(a);
    for (int r : moving_rows)  // a violated row's points move with its zone
      for (const auto& t : p.rows[r].terms) add_point(t.point);
    const int nzone = zp.nzone = int(global.size());
    std::vector<int>& zone_rows = zp.row_ids;
    for (int i = 0; i < nzone; ++i)
      for (int r : rows_of[global[i]]) zone_rows.push_back(r);
    std::sort(zone_rows.begin(), zone_rows.end());
    zone_rows.erase(std::unique(zone_rows.begin(), zone_rows.end()), zone_rows.end());
    for (int r : zone_rows)
      for (const auto& t : p.rows[r].terms) add_point(t.point);
    const int m = int(global.size());
    z.mass.resize(m);
    z.target.resize(m, 3);
    z.fixed.assign(m, 0);
    if (p.fallback.rows() == n) z.fallback.resize(m, 3);
    for (int i = 0; i < m; ++i) {
      const int g = global[i];
      z.mass[i] = p.mass[g];
      const bool outside = i >= nzone;
      z.fixed[i] = p.fixed[g] || outside;
      z.target.row(i) = outside || p.fixed[g] ? x.row(g) : p.target.row(g);
      if (p.fallback.rows() == n) z.fallback.row(i) = outside || p.fixed[g] ? x.row(g) : p.fallback.row(g);
    }
    for (int k : elems) {
      ProjElement e = p.elements[k];
      for (int& a : e.v) a = local.at(a);
      e.source = k;
      z.elements.push_back(e);
    }
    for (int r : zone_rows) {
      LinearRow row = p.rows[r];
      for (auto& t : row.terms) t.point = local.at(t.point);
      if (row.frame)
        for (int& a : row.frame->v) a = local.at(a);
      z.rows.push_back(row);
    }
    // The metric restricted to the zone's own points: the points outside stay where they are,
    // so their part of a block drops out (a principal submatrix: still a metric).
    std::vector<int> taken;
    for (int i = 0; i < nzone; ++i)
      for (const int b : metric_of[global[i]]) {
        if (block_taken[b]) continue;
        block_taken[b] = 1;
        taken.push_back(b);
        MetricBlock mb = p.metric[b];
        for (int& v : mb.v) {
          const auto it = v >= 0 ? local.find(v) : local.end();
          v = it != local.end() && it->second < nzone ? it->second : -1;
        }
        z.metric.push_back(mb);
      }
    for (const int b : taken) block_taken[b] = 0;
    return zp;
  };
  // what a zone's solve spent, in the report and the outcome
  auto add_spent = [&](const SolveReport& r) {
    out.iterations += r.iterations;
    out.rescued += r.rescued;
    out.numerics += r.numerics;
    out.phases += r.phases;
  };
  auto count_zone = [&](size_t elements, const SolveReport& zr) {
    oc.zone_elements += long(elements);
    oc.work += long(elements) * zr.iterations;
    add_spent(zr);
  };
  // x at a zone's points, in the zone's order
  auto positions_at = [&](const std::vector<int>& global) {
    Points q(long(global.size()), 3);
    for (size_t i = 0; i < global.size(); ++i) q.row(long(i)) = x.row(global[i]);
    return q;
  };
  // deferred rounds (LocalSettings::defer_rounds): which elements a one-round zone solve moved
  bool deferring = ls.defer_rounds && solver.uses_frames() && s.max_rounds > 1;
  std::vector<char> solved(ne, 0);
  std::map<std::vector<int>, std::vector<double>> zone_duals;  // a zone's last optimal solve's duals
  // per element, the lower LMI's dual and frame of its last optimal zone solve (what prices the
  // deferred rounds; frame_round_gain), where the solver gives them
  std::vector<Mat3> solved_z(deferring ? ne : 0, Mat3::Zero()), solved_frame(deferring ? ne : 0);
  std::vector<char> priced(deferring ? ne : 0, 0);
  SolverSettings zs = s;
  zs.warm_first_round = false;  // a zone is a new problem: duals held from another would mislead
  // The rounds of the deferred zones: each group of solved elements that share points goes on
  // from x, its first frames x's own (for which x is feasible, so the solve can only lower the
  // objective), while the largest change of a binding frame says another round can pay.
  auto rounds_pass = [&] {
    UnionFind uf(n);
    for (int k = 0; k < ne; ++k)
      if (solved[k])
        for (int a = 1; a < 4; ++a) uf.unite(p.elements[k].v[0], p.elements[k].v[a]);
    std::unordered_map<int, std::vector<int>> groups;
    for (int k = 0; k < ne; ++k)
      if (solved[k]) groups[uf.find(p.elements[k].v[0])].push_back(k);
    for (auto& [root, elems] : groups) {
      ZoneProblem zp = build_zone(elems, {});
      ProjectionProblem& z = zp.z;
      const Points x0 = positions_at(zp.global);
      // x was solved in the frames of the targets (or, where those admitted nothing, of other
      // positions: then this overstates the change, and the round is tried)
      update_frames(z, z.target);
      double binding = 0;
      if (update_frames(z, x0, &binding) < 1e-12 || !another_round_pays(binding, s.round_tolerance)) continue;
      // priced where every element's last zone solve left its dual (its frame then: the targets',
      // or others where those admitted nothing), as project() prices its rounds
      if (s.price_rounds && !has_frame_rows(z) && !z.elements.empty() &&
          std::all_of(elems.begin(), elems.end(), [&](int k) { return priced[size_t(k)] != 0; })) {
        std::vector<Mat3> solved(elems.size()), zd(elems.size());
        for (size_t i = 0; i < elems.size(); ++i) {
          solved[i] = solved_frame[size_t(elems[i])];
          zd[i] = solved_z[size_t(elems[i])];
        }
        if (!priced_round_pays(frame_round_gain(z, solved, zd, x0), check_problem(z, x0).objective, s.round_tolerance))
          continue;
      }
      ++zones_total;
      // a group that is one zone as solved goes on from that solve's duals, as a round would
      if (const auto it = zone_duals.find(elems); it != zone_duals.end()) solver.restore_duals(it->second);
      Points xz;
      SolveReport zr = project(z, solver, zs, xz, nullptr, &x0);
      count_zone(elems.size(), zr);
      if (zr.status != SolveStatus::Optimal) continue;  // x stays: it meets the limits
      const ProblemCheck before = check_problem(z, x0), after = check_problem(z, xz);
      if (after.objective >= before.objective || after.flipped > before.flipped) continue;
      for (int i = 0; i < zp.nzone; ++i)
        if (!z.fixed[i]) x.row(zp.global[size_t(i)]) = xz.row(i);
    }
  };
  if (ls.whole_at_once) {
    Points xw;
    SolveReport w = project_whole(xw);
    oc.global_iterations = w.iterations;
    if (w.status == SolveStatus::Optimal) {
      x = xw;
      w.wall_s = elapsed();
      oc.whole_at_once = true;
      publish();
      return w;
    }
    add_spent(w);  // what it spent stays counted; the zones start from the targets as always
  }
  out.status = SolveStatus::IterationLimit;
  int rings = std::max(1, ls.rings);
  std::vector<char> forced_row(p.rows.size(), 0);  // rows of a zone that was infeasible with them held
  for (int pass = 0;; ++pass) {
    std::vector<int> seeds;
    for (int k = 0; k < ne; ++k) {
      const ElementCheck c = check_element(p.elements[k], x);
      if (c.violation > detect || c.flipped) seeds.push_back(k);
    }
    const ProblemCheck c = check_problem(p, x);
    const double row_violation = c.max_row_violation;
    out.trace.push_back({elapsed(), c.max_violation, c.flipped, c.objective, row_violation, 0, 0, pass});
    if (seeds.empty() && row_violation <= detect) {
      if (deferring) {  // the rounds, then a check of what they moved
        deferring = false;
        rounds_pass();
        continue;
      }
      out.status = SolveStatus::Optimal;
      break;
    }
    if (pass >= ls.max_passes) {
      out.message = "elements still outside their limits after " + std::to_string(ls.max_passes) + " passes";
      // (not where whole_at_once tried the same projection, from the same start, already)
      if (ls.whole_when_exhausted && !ls.whole_at_once) {
        // Zones grown this far around a push that spreads over a taut sheet still end at a border
        // where the limits break; the whole problem is what they were growing towards.
        Points xw;
        SolveReport w = project_whole(xw);
        add_spent(w);
        oc.whole_finish = true;
        oc.global_iterations = w.iterations;
        if (w.status == SolveStatus::Optimal) {
          x = xw;
          out.status = SolveStatus::Optimal;
          out.message.clear();
          oc.whole_kept = true;
        } else {
          out.message += "; the whole problem's projection ended " + std::string(to_string(w.status)) +
                         (w.message.empty() ? "" : " (" + w.message + ")");
        }
      }
      break;
    }
    out.rounds = pass + 1;
    // zones: the seeds and one ring around them, merged through shared points. Zones only grow
    // from pass to pass (the paper's "as SL zones expand"): a zone re-projected on its own again
    // would pull its earlier neighbours back towards their violating targets.
    {
      std::vector<int> frontier = seeds;
      std::vector<char> reached(ne, 0);
      for (int k : seeds) reached[k] = 1;
      for (int ring = 0; ring < rings && !frontier.empty(); ++ring) {
        std::vector<int> next;
        for (int k : frontier)
          for (int a : p.elements[k].v)
            for (int m : touching[a]) {
              in_zone[m] = 1;
              if (!reached[m]) reached[m] = 1, next.push_back(m);
            }
        frontier = std::move(next);
      }
      if (pass + 1 >= ls.ring_factor_from) rings = int(std::min<long>(long(rings) * std::max(1, ls.ring_factor), ne));
    }
    // violated rows pull their points' elements in, and join their points into one zone
    std::vector<int> violated_rows;
    for (int r = 0; r < int(p.rows.size()); ++r) {
      const double v = row_truth(p.rows[r], x);
      if (!p.rows[r].terms.empty() && (forced_row[r] || p.rows[r].lo - v > detect || v - p.rows[r].hi > detect)) {
        violated_rows.push_back(r);
        for (const auto& t : p.rows[r].terms)
          for (int m : touching[t.point]) in_zone[m] = 1;
      }
    }
    UnionFind uf(n);
    for (int k = 0; k < ne; ++k)
      if (in_zone[k])
        for (int a = 1; a < 4; ++a) uf.unite(p.elements[k].v[0], p.elements[k].v[a]);
    for (int r : violated_rows)
      for (const auto& t : p.rows[r].terms) uf.unite(p.rows[r].terms[0].point, t.point);
    std::unordered_map<int, std::vector<int>> zones;
    std::vector<char> has_seed(n, 0);
    for (int k : seeds) has_seed[uf.find(p.elements[k].v[0])] = 1;
    for (int r : violated_rows) {
      const int root = uf.find(p.rows[r].terms[0].point);
      has_seed[root] = 1;
      zones[root];  // a zone of rows alone (points no element touches) is still solved
    }
    for (int k = 0; k < ne; ++k)
      if (in_zone[k] && has_seed[uf.find(p.elements[k].v[0])]) zones[uf.find(p.elements[k].v[0])].push_back(k);
    if (ls.auto_global) {
      long covered = 0;
      for (const auto& [root, elems] : zones) covered += long(elems.size());
      if (pass == 0 && double(covered) > ls.global_share * double(ne))
        return go_global("zones cover " + std::to_string(covered) + " of " + std::to_string(ne) + " elements");
    }
    zones_total += int(zones.size());
    for (auto& [root, elems] : zones) {
      std::vector<int> moving_rows;
      for (int r : violated_rows)
        if (uf.find(p.rows[r].terms[0].point) == root) moving_rows.push_back(r);
      ZoneProblem zp = build_zone(elems, moving_rows);
      ProjectionProblem& z = zp.z;
      const std::vector<int>& global = zp.global;
      const std::vector<int>& zone_rows = zp.row_ids;
      const int nzone = zp.nzone;
      const int m = int(global.size());
      Points xz;
      SolverSettings one = zs;
      if (deferring) one.max_rounds = 1;
      // a zone of a later pass holds elements the earlier passes moved to within their limits:
      // their frames at those positions admit them, where the targets' may admit nothing
      std::optional<Points> x_now;
      if (pass > 0) x_now = positions_at(global);
      ProjectionProblem solved_in;  // (deferring: the frames xz was solved in)
      SolveReport zr =
          project(z, solver, one, xz, deferring ? &solved_in : nullptr, nullptr, x_now ? &*x_now : nullptr);
      if (deferring) {
        // (a solve that was not optimal, or that SDPA answered, leaves its elements unpriced)
        if (zr.status == SolveStatus::Optimal) zone_duals[elems] = solver.save_duals();
        std::vector<Mat3> zl;
        const bool have = zr.status == SolveStatus::Optimal && zr.rescued == 0 && solver.lower_duals(z, zl);
        for (size_t i = 0; i < elems.size(); ++i) {
          const size_t k = size_t(elems[i]);
          priced[k] = have;
          if (have) solved_z[k] = zl[i], solved_frame[k] = solved_in.elements[i].frame;
        }
      }
      count_zone(elems.size(), zr);
      // checked after every zone, so that what local mode spends before giving up is bounded by
      // about global_work of a whole projection (plus one zone)
      if (ls.auto_global && double(oc.work) > ls.global_work * global_work)
        return go_global("zones took " + std::to_string(oc.work) + " element-iterations by pass " +
                         std::to_string(pass + 1) + ", more than " + std::to_string(ls.global_work) +
                         " of a global projection's estimate");
      // Held points (the other points of rows that reach into the zone) can make a zone
      // infeasible that a larger one is not: grow it and solve again in the next pass. Growing
      // frees the held points, so it can help only where the certificate of infeasibility leans
      // on them; one that does not (layers pressed together by their contact rows) holds for any
      // larger zone too, and each larger solve would take as long to prove it again. A zone that
      // holds nothing but pinned points is infeasible for good as well.
      bool held_matter = true;
      if (zr.status == SolveStatus::Infeasible && zr.certificate_force.size() == size_t(m)) {
        double held = 0;
        for (int i = nzone; i < m; ++i)
          if (!p.fixed[global[i]]) held = std::max(held, zr.certificate_force[size_t(i)]);
        held_matter = held >= ls.held_force_share;
      }
      if (zr.status == SolveStatus::Infeasible && held_matter) {
        bool grew = false;
        for (int i = 0; i < nzone; ++i)
          for (int k : touching[global[i]])
            if (!in_zone[k]) in_zone[k] = 1, grew = true;
        for (int i = nzone; i < m; ++i)
          if (!p.fixed[global[i]]) grew = true;
        if (grew) {
          for (int r : zone_rows) forced_row[r] = 1;  // their held points join the zone next time
          continue;
        }
      }
      if (zr.status != SolveStatus::Optimal && zr.status != SolveStatus::IterationLimit) {
        for (int k : zr.offending) out.offending.push_back(z.elements[k].source);
        out.status = zr.status;
        out.proven = zr.proven;
        out.message = "zone of " + std::to_string(elems.size()) + " elements: " + zr.message;
      }
      for (int i = 0; i < nzone; ++i)
        if (!z.fixed[i]) x.row(global[i]) = xz.row(i);
      if (zr.status != SolveStatus::Optimal && zr.status != SolveStatus::IterationLimit) return done();
      for (int k : elems) solved[k] = 1;
    }
  }
  return done();
}

}  // namespace taut
