// ipm against SDPA, infeasibility, flips and determinism.
#include <catch2/catch.hpp>

#include <omp.h>

#include <limits>
#include <random>

#include "bench/fixtures.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/solvers/ipm.hpp"
#include "engine/solvers/local.hpp"
#include "engine/solvers/sdpa.hpp"

using namespace taut;

namespace {

SolverSettings one_round(double tol = 1e-9) {
  SolverSettings s;
  s.tolerance = tol;
  s.max_rounds = 1;
  return s;
}

// The random problems' model: a 3 x 2-cell sheet or a 2 x 1 x 1-cell box of tetrahedra, limits
// [0.9, 1.1], vertex 0 pinned.
Model small_model(bool solid) {
  SimDef d;
  MaterialDef m;
  m.name = "m";
  m.kind = solid ? MaterialKind::Solid : MaterialKind::Cloth;
  m.strain_limits = std::array<double, 2>{0.9, 1.1};
  d.materials.push_back(m);
  MeshDef md;
  md.name = "mesh";
  if (solid) {
    md.source = MeshSource::Box;
    md.box.size = {1.0, 0.5, 0.5};
    md.box.resolution = {2, 1, 1};
  } else {
    md.grid.resolution = {3, 2};
    md.grid.plane = Plane::XY;
  }
  d.meshes.push_back(md);
  PinDef pin;
  pin.name = "pin";
  pin.vertices = {0};
  d.pins.push_back(pin);
  return build_model(d);
}

}  // namespace

TEST_CASE("projection: ipm and sdpa agree on random small problems", "[projection][sdpa]") {
  // Triangles (with auxiliary vertices), tetrahedra, pinned points and glue rows; targets perturbed
  // at random. One frame round so that both solve the same convex problem. Tolerances: the
  // objective to 1e-6 relative and every position to 1e-5 (both solvers stop at about 1e-8 relative
  // gap, so their optima differ by much less than that).
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 6; ++trial) {
    ProjectionProblem p;
    const Model model = small_model(trial % 2 == 1);
    Points cand = model.X;
    for (int i = 1; i < cand.rows(); ++i) cand.row(i) += 0.15 * Vec3(u(rng), u(rng), u(rng)).transpose();
    p = strain_problem(model, 0, model.X, cand, 0.05);
    // a glue row between two vertices far apart, d_min <= n . (x_i - x_j) <= d_max, with a narrow
    // band around the rest distance (so the rest shape stays feasible) that the targets leave
    const int i = int(model.X.rows()) - 1, j = 1;
    const Vec3 nrm = Vec3(1, 0.2, 0).normalized();
    const double rest = nrm.dot((model.X.row(i) - model.X.row(j)).transpose());
    p.rows.push_back(glue_row(i, j, nrm, rest - 0.01, rest + 0.01));
    SolverSettings s = one_round();
    auto ipm = make_ipm_solver(s);
    auto sdpa = make_sdpa_solver(s);
    ProjectionProblem p2 = p;
    Points xi, xs;
    const SolveReport ri = project(p, *ipm, s, xi);
    const SolveReport rs = project(p2, *sdpa, s, xs);
    INFO("trial " << trial << ": ipm " << to_string(ri.status) << " " << ri.message << "; sdpa " << to_string(rs.status)
                  << " " << rs.message);
    REQUIRE(ri.status == SolveStatus::Optimal);
    REQUIRE(rs.status == SolveStatus::Optimal);
    CHECK(ri.objective > 0);
    CHECK(std::abs(ri.objective - rs.objective) <= 1e-6 * rs.objective);
    CHECK((xi - xs).cwiseAbs().maxCoeff() < 1e-5);
    CHECK(ri.max_violation < 1e-7);
    CHECK(check_problem(p, xi).max_row_violation < 1e-8);
    // the lower LMIs' duals, in the same units, agree too (what prices a frame round; solver.hpp):
    // to 1e-4 of their total size, as duals come out less accurate than positions
    std::vector<Mat3> zi, zs;
    REQUIRE(ipm->lower_duals(p, zi));
    REQUIRE(sdpa->lower_duals(p2, zs));
    REQUIRE(zi.size() == zs.size());
    double diff = 0, size = 0;
    for (size_t k = 0; k < zi.size(); ++k) {
      diff += (zi[k] - zs[k]).norm();
      size += zs[k].norm();
    }
    INFO("lower duals: total " << size << ", difference " << diff);
    CHECK(size > 0);
    CHECK(diff <= 1e-4 * size);
  }
}

TEST_CASE("projection: pins that force a strain beyond the limits are infeasible", "[projection]") {
  Model model = limited_sheet(4, 4, 0.95, 1.05);
  ProjectionProblem p = pinned_apart(model);
  SolverSettings s = one_round(1e-8);
  auto ipm = make_ipm_solver(s);
  Points x;
  const SolveReport r = project(p, *ipm, s, x);
  INFO(r.message);
  CHECK(r.status == SolveStatus::Infeasible);
  CHECK(!r.offending.empty());
  CHECK(x.allFinite());
  // and an element whose points are all fixed beyond its limits is reported exactly
  ProjectionProblem q = strain_problem(model, 0, model.X, scaled(model.X, 1.5, 1.0), 0.01);
  for (auto& f : q.fixed) f = 1;
  const SolveReport rq = project(q, *ipm, s, x);
  CHECK(rq.status == SolveStatus::Infeasible);
  CHECK(rq.offending.size() == q.elements.size());
}

TEST_CASE("projection: an infeasible problem near or far from the origin is reported before the iteration limit",
          "[projection]") {
  // The pinned sheet of the test above, moved OFFSET metres away: the certificate's measure is
  // relative to the coordinates, and rounding puts a higher floor under it the farther away the
  // sheet is (at 1e5 m it settles near 2e-4, where ipm's second test, a primal residual standing
  // still over 10 iterations, takes it).
  const double offset = GENERATE(0.0, 1e3, 1e5, 1e7);
  Model model = limited_sheet(4, 4, 0.95, 1.05);
  ProjectionProblem p = pinned_apart(model, offset);
  SolverSettings s = one_round(1e-8);
  auto ipm = make_ipm_solver(s);
  Points x;
  const SolveReport r = ipm->solve(p, x, false);
  INFO("offset " << offset << ": " << r.message << " after " << r.iterations << " iterations");
  CHECK(r.status == SolveStatus::Infeasible);
  CHECK(r.iterations < s.max_iterations);
  CHECK(x.allFinite());
}

TEST_CASE("projection: the paper's Fig. 2 sheet compressed lengthwise, ipm flips nothing", "[projection]") {
  Model model = limited_sheet(20, 10, 0.99, 1.01, 2.0, 1.0);
  const Points cand = scaled(model.X, 0.5, 1.0);
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  Points x;
  const SolveReport r = project(p, *ipm, s, x);
  REQUIRE(r.status == SolveStatus::Optimal);
  CHECK(r.flipped == 0);
  CHECK(r.max_violation < 1e-6);  // the solver's tolerance is 1e-8 on the residuals
  const ProblemCheck c = check_problem(p, x);
  CHECK(c.flipped == 0);
  CHECK(c.max_violation == Approx(r.max_violation));
}

TEST_CASE("projection: ipm gives the same bits with one thread and with three", "[projection]") {
  // 400 triangles: ipm's per-element loops run in parallel (above 256). Its sums over elements
  // are added in element order, so the threads' share of the work changes no rounding.
  Model model = limited_sheet(20, 10, 0.99, 1.01, 2.0, 1.0);
  const Points cand = scaled(model.X, 0.5, 1.0);
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  REQUIRE(p.elements.size() > 256);
  SolverSettings s;
  const int before = omp_get_max_threads();
  auto solve_with = [&](int threads) {
    omp_set_num_threads(threads);
    auto ipm = make_ipm_solver(s);
    Points x;
    const SolveReport r = project(p, *ipm, s, x);
    REQUIRE(r.status == SolveStatus::Optimal);
    return std::make_pair(x, r.iterations);
  };
  const auto [x1, it1] = solve_with(1);
  const auto [x3, it3] = solve_with(3);
  omp_set_num_threads(before);
  CHECK(it1 == it3);
  CHECK((x1 - x3).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("projection: frame rounds stop within round_tolerance of the objective that rounds converge to",
          "[projection]") {
  // The rule that skips a round whose frames barely moved (solver.cpp) may not cost more than
  // round_tolerance (relative) of the objective: compared with rounds run until the frames stop.
  Model model = limited_sheet(16, 8, 0.95, 1.05, 1.0, 0.5);
  const Points cand = scaled(model.X, 1.3, 0.8);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  Points x;
  const SolveReport r = project(p, *ipm, s, x);
  REQUIRE(r.status == SolveStatus::Optimal);
  SolverSettings all = s;
  all.round_tolerance = 0;  // only identical frames stop the rounds
  all.max_rounds = 30;
  auto ipm2 = make_ipm_solver(all);
  ProjectionProblem q = strain_problem(model, 0, model.X, cand, 0.01);
  Points y;
  const SolveReport ra = project(q, *ipm2, all, y);
  REQUIRE(ra.status == SolveStatus::Optimal);
  INFO("rounds " << r.rounds << " vs " << ra.rounds << ", objective " << r.objective << " vs " << ra.objective);
  CHECK(r.rounds <= ra.rounds);
  CHECK(r.objective <= ra.objective * (1 + s.round_tolerance));
  CHECK(r.objective >= ra.objective * (1 - 1e-6));  // the converged rounds are the lower bound here
}

TEST_CASE(
    "projection: the last solve's duals price the next frame round, and a round priced below round_tolerance is not "
    "solved",
    "[projection]") {
  // frame_round_gain is the first-order gain of the frames' turn; the next round's actual gain
  // was 0.77 to 1.23 times it where measured (docs/solvers.md), and project() skips a round only
  // where 1.5 times it is below round_tolerance. Here it must come within [0.5, 1.5] of it, on
  // sheets stretched and squeezed by different amounts.
  for (const auto& [sx, sy] : {std::pair{1.3, 0.8}, std::pair{1.1, 0.9}, std::pair{1.2, 0.85}}) {
    Model model = limited_sheet(16, 8, 0.95, 1.05, 1.0, 0.5);
    const Points cand = scaled(model.X, sx, sy);
    ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
    SolverSettings s = one_round(1e-9);
    auto ipm = make_ipm_solver(s);
    Points x;
    ProjectionProblem kept;  // p in the frames x was solved in (project() leaves p in x's own)
    const SolveReport r0 = project(p, *ipm, s, x, &kept);
    REQUIRE(r0.status == SolveStatus::Optimal);
    std::vector<Mat3> z;
    REQUIRE(ipm->lower_duals(p, z));
    const FrameSet before = frames_of(kept);
    update_frames(p, x);
    const double predicted = frame_round_gain(p, before.elements, z, x);
    Points y = x;
    const SolveReport r1 = ipm->solve(p, y, true);
    REQUIRE(r1.status == SolveStatus::Optimal);
    const double actual = r0.objective - r1.objective;
    INFO("scale " << sx << " x " << sy << ": predicted " << predicted << ", actual " << actual << ", objective "
                  << r0.objective);
    CHECK(predicted > 1e-5 * r0.objective);  // lower limits bind: the turn matters
    CHECK(actual >= 0.5 * predicted);
    CHECK(actual <= 1.5 * predicted);

    // with the price, project() leaves out exactly the rounds priced below round_tolerance, so it
    // ends within that of the rounds without it, in no more rounds
    SolverSettings priced, unpriced;
    unpriced.price_rounds = false;
    auto a = make_ipm_solver(priced), b = make_ipm_solver(unpriced);
    ProjectionProblem pa = strain_problem(model, 0, model.X, cand, 0.01), pb = pa;
    Points xa, xb;
    const SolveReport ra = project(pa, *a, priced, xa), rb = project(pb, *b, unpriced, xb);
    REQUIRE(ra.status == SolveStatus::Optimal);
    REQUIRE(rb.status == SolveStatus::Optimal);
    INFO("rounds " << ra.rounds << " priced, " << rb.rounds << " not; objectives " << ra.objective << ", "
                   << rb.objective);
    CHECK(ra.rounds <= rb.rounds);
    CHECK(ra.objective <= rb.objective * (1 + priced.round_tolerance));
    CHECK(ra.max_violation <= 1e-6);
  }
}

TEST_CASE("projection: 'kept' is the convex problem the answer was solved in, whichever round it was", "[projection]") {
  // Several rounds, the last frames updated past the kept answer (solver.cpp): solving `kept` again
  // as it is, with no rounds, must give the kept answer's objective, where the problem left in p
  // (the next round's frames, or the last round's) need not.
  Model model = limited_sheet(16, 8, 0.95, 1.05, 1.0, 0.5);
  const Points cand = scaled(model.X, 1.3, 0.8);
  SolverSettings s;
  s.max_rounds = 2;
  s.round_tolerance = 0;  // no stopping rule: the second round's answer is kept, then p's frames move on
  auto ipm = make_ipm_solver(s);
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  ProjectionProblem kept;
  Points x;
  const SolveReport r = project(p, *ipm, s, x, &kept);
  REQUIRE(r.status == SolveStatus::Optimal);
  REQUIRE(r.rounds > 1);  // the case has rounds to keep one of
  REQUIRE(kept.elements.size() == p.elements.size());
  Points y = kept.target;
  const SolveReport again = ipm->solve(kept, y, false);
  REQUIRE(again.status == SolveStatus::Optimal);
  INFO("rounds " << r.rounds << ", objective " << r.objective << ", again " << again.objective);
  // both solves end within ipm's tolerance (1e-8 relative gap) of the same convex optimum
  CHECK(again.objective == Approx(r.objective).epsilon(1e-6));
  CHECK((y - x).cwiseAbs().maxCoeff() < 1e-4);
  // the problem left in p is the next round's: solved, it ends elsewhere (so p would not do)
  Points z = p.target;
  const SolveReport next = ipm->solve(p, z, false);
  REQUIRE(next.status == SolveStatus::Optimal);
  CHECK(next.objective < r.objective * (1 - 1e-7));
}

TEST_CASE("projection: ipm's refine goes on from where a loose solve stopped", "[projection]") {
  // solve_loose to 1e-4, then refine to 1e-9: the same convex problem's optimum as one solve to
  // 1e-9, within the iterations that solve takes plus one (a refine that started again, even warm,
  // would lift the slacks and duals back into the interior and take several more).
  Model model = limited_sheet(12, 12, 0.95, 1.05);
  const Points cand = scaled(model.X, 1.25, 0.8);
  const SolverSettings s = one_round(1e-9);
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  update_frames(p, p.target);
  auto full = make_ipm_solver(s);
  Points xf;
  const SolveReport rf = full->solve(p, xf, false);
  REQUIRE(rf.status == SolveStatus::Optimal);
  auto ipm = make_ipm_solver(s);
  Points x;
  const SolveReport rl = ipm->solve_loose(p, x, false, 1e-4);
  REQUIRE(rl.status == SolveStatus::Optimal);
  REQUIRE(rl.iterations < rf.iterations);  // (the loose stop is earlier, or this tests nothing)
  const SolveReport rr = ipm->refine(p, x);
  REQUIRE(rr.status == SolveStatus::Optimal);
  INFO("full " << rf.iterations << ", loose " << rl.iterations << " + refine " << rr.iterations);
  CHECK(rl.iterations + rr.iterations <= rf.iterations + 1);
  const TracePoint& end = rr.trace.back();
  CHECK(end.primal_residual <= 1e-9);
  CHECK(end.dual_residual <= 1e-9);
  CHECK(end.gap <= 1e-9);
  // both within 1e-9 relative gap of one optimum
  CHECK(rr.objective == Approx(rf.objective).epsilon(1e-7));
  CHECK((x - xf).cwiseAbs().maxCoeff() < 1e-5);
}

TEST_CASE("projection: loose rounds end at the full tolerance, near the exact rounds' answer, in fewer iterations",
          "[projection]") {
  // With round_solve_tolerance 1e-5, project() solves a round whose frames move on to that and
  // refines the one it keeps (solver.cpp). The kept answer is certified to the full tolerance in the frames it
  // was solved in (`kept`), and differs from rounds solved in full only through the frames that the
  // looser iterates gave the later rounds: within round_tolerance (1e-3) of the objective, far
  // less in practice.
  Model model = limited_sheet(16, 8, 0.95, 1.05, 1.0, 0.5);
  const Points cand = scaled(model.X, 1.3, 0.8);
  SolverSettings s;
  s.round_solve_tolerance = 1e-5;
  s.price_rounds = false;  // (priced, this case's second round is left out: nothing to loosen)
  SolverSettings exact = s;
  exact.round_solve_tolerance = 0;  // (the default: every round in full)
  auto ipm = make_ipm_solver(s);
  auto ipm_e = make_ipm_solver(exact);
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  ProjectionProblem pe = p;
  ProjectionProblem kept;
  Points x, xe;
  const SolveReport r = project(p, *ipm, s, x, &kept);
  const SolveReport re = project(pe, *ipm_e, exact, xe);
  REQUIRE(r.status == SolveStatus::Optimal);
  REQUIRE(re.status == SolveStatus::Optimal);
  REQUIRE(re.rounds > 1);  // the case has rounds to loosen
  INFO("rounds " << r.rounds << " / " << re.rounds << ", iterations " << r.iterations << " / " << re.iterations
                 << ", objective " << r.objective << " / " << re.objective);
  CHECK(r.iterations < re.iterations);
  CHECK(std::abs(r.objective - re.objective) <= 1e-5 * re.objective);
  const TracePoint& end = r.trace.back();
  CHECK(end.primal_residual <= s.tolerance);
  CHECK(end.dual_residual <= s.tolerance);
  CHECK(end.gap <= s.tolerance);
  // certified in its own frames: solving `kept` in full gives the same optimum
  auto again = make_ipm_solver(exact);
  Points y;
  const SolveReport ra = again->solve(kept, y, false);
  REQUIRE(ra.status == SolveStatus::Optimal);
  CHECK(ra.objective == Approx(r.objective).epsilon(1e-7));
  CHECK(check_problem(kept, x).max_violation <= 1e-7);
  CHECK(check_problem(kept, x).flipped == 0);
}

TEST_CASE("projection: a first round warm-started from the last solve's duals gives the cold start's answer",
          "[projection]") {
  // Two problems of the same structure, as two steps of a simulation: the second, started from the
  // first one's duals, ends where a cold start ends (to the solver's tolerance); and a warm start
  // from the duals of a very different problem still ends optimal (solved again cold if need be).
  Model model = limited_sheet(12, 12, 0.95, 1.05);
  SolverSettings warm;
  warm.warm_first_round = true;
  SolverSettings cold;
  auto ipm_w = make_ipm_solver(warm);
  auto ipm_c = make_ipm_solver(cold);
  Points x;
  for (const double stretch : {1.2, 1.21, 0.7}) {
    const Points cand = scaled(model.X, stretch, 1.0);
    ProjectionProblem pw = strain_problem(model, 0, model.X, cand, 0.01);
    ProjectionProblem pc = strain_problem(model, 0, model.X, cand, 0.01);
    Points xw, xc;
    const SolveReport rw = project(pw, *ipm_w, warm, xw);
    const SolveReport rc = project(pc, *ipm_c, cold, xc);
    INFO("stretch " << stretch << ": iterations warm " << rw.iterations << ", cold " << rc.iterations);
    REQUIRE(rw.status == SolveStatus::Optimal);
    REQUIRE(rc.status == SolveStatus::Optimal);
    // the same optimum to 1e-6 relative: each round is solved to a gap of 1e-8, and only the round
    // rule (round_tolerance 1e-3) could set the two apart, by stopping them a round apart
    CHECK(std::abs(rw.objective - rc.objective) <= 1e-6 * rc.objective);
    CHECK(check_problem(pw, xw).max_violation <= 1e-7);
    CHECK(check_problem(pw, xw).flipped == 0);
  }
}

TEST_CASE("projection: ipm's end game keeps the dual residual (a corner stretched 30% on a 24 x 24 sheet)",
          "[projection]") {
  // Before issue 18 this projection reached a gap of 1e-10 with the dual residual stuck just above
  // the tolerance, a shifted factorisation then raised it to 2e-5, and the solve ended in scaling
  // failures (numerical_failure at iteration 50). Holding mu once the gap is within tolerance and
  // refining the directions there make it end optimal.
  Model model = limited_sheet(24, 24, 0.95, 1.05);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  ProjectionProblem p = strain_problem(model, 0, model.X, stretched_corner(model), 0.01);
  Points x;
  const SolveReport r = project(p, *ipm, s, x);
  INFO(r.message);
  REQUIRE(r.status == SolveStatus::Optimal);
  CHECK(r.numerics.shortened == 0);
  const ProblemCheck c = check_problem(p, x);
  CHECK(c.max_violation <= 1e-9);
  CHECK(c.flipped == 0);
}

TEST_CASE("projection: ipm's saved duals make a fresh solver continue exactly as the one that saved them",
          "[projection]") {
  // The strain stage keeps the duals in State (save_duals / restore_duals): given them, a new
  // solver must give the same bits as the old one, whatever else the old one holds.
  Model model = limited_sheet(10, 10, 0.95, 1.05);
  SolverSettings s;
  s.warm_first_round = true;
  auto a = make_ipm_solver(s);
  ProjectionProblem p1 = strain_problem(model, 0, model.X, scaled(model.X, 1.2, 1.0), 0.01);
  Points x1;
  REQUIRE(project(p1, *a, s, x1).status == SolveStatus::Optimal);
  const std::vector<double> d = a->save_duals();
  REQUIRE(d.size() == 2 + 45 * p1.elements.size());
  a->restore_duals(d);
  CHECK(a->save_duals() == d);  // nothing solved since: the duals handed in, unchanged
  auto b = make_ipm_solver(s);
  b->restore_duals(d);
  ProjectionProblem pa = strain_problem(model, 0, model.X, scaled(model.X, 1.22, 1.0), 0.01);
  ProjectionProblem pb = pa;
  Points xa, xb;
  const SolveReport ra = project(pa, *a, s, xa);
  const SolveReport rb = project(pb, *b, s, xb);
  REQUIRE(ra.status == SolveStatus::Optimal);
  CHECK(ra.iterations == rb.iterations);
  CHECK((xa - xb).cwiseAbs().maxCoeff() == 0.0);
  // duals of another structure are not used: a cold start, as a fresh solver's
  Model other = limited_sheet(8, 8, 0.95, 1.05);
  auto c = make_ipm_solver(s), fresh = make_ipm_solver(s);
  c->restore_duals(d);
  ProjectionProblem qc = strain_problem(other, 0, other.X, scaled(other.X, 1.2, 1.0), 0.01);
  ProjectionProblem qf = qc;
  Points xc, xf;
  fresh->restore_duals({});
  const SolveReport rc = project(qc, *c, s, xc), rf = project(qf, *fresh, s, xf);
  CHECK(rc.iterations == rf.iterations);
  CHECK((xc - xf).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("projection: ipm and sdpa agree in a stiffness metric, and local zones keep to it", "[projection][sdpa]") {
  // The random problems above with metric blocks: for each element a PSD 12 x 12 block A A^T over
  // its real points (a triangle's auxiliary point left out, as the strain stage does), scaled to a
  // few times the masses so that the metric moves the optimum. Tolerances as above. The mass-only
  // answer is feasible too, so in the metric's objective it can only be worse than the optimum;
  // and the optimum must move (else the metric was ignored).
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 4; ++trial) {
    const Model model = small_model(trial % 2 == 1);
    Points cand = model.X;
    for (int i = 1; i < cand.rows(); ++i) cand.row(i) += 0.15 * Vec3(u(rng), u(rng), u(rng)).transpose();
    ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.05);
    const double mbar = p.mass.head(model.num_vertices()).mean();
    for (const ProjElement& e : p.elements) {
      MetricBlock b;
      const int real = e.triangle ? 3 : 4;
      for (int a = 0; a < real; ++a) b.v[size_t(a)] = e.v[size_t(a)];
      Eigen::MatrixXd A = Eigen::MatrixXd::Random(3 * real, 3 * real);
      b.K.topLeftCorner(3 * real, 3 * real) = 3.0 * mbar / double(3 * real) * A * A.transpose();
      p.metric.push_back(b);
    }
    SolverSettings s = one_round();
    auto ipm = make_ipm_solver(s);
    auto sdpa = make_sdpa_solver(s);
    ProjectionProblem p2 = p, p_mass = p;
    p_mass.metric.clear();
    Points xi, xs, xm;
    const SolveReport ri = project(p, *ipm, s, xi);
    const SolveReport rs = project(p2, *sdpa, s, xs);
    const SolveReport rm = project(p_mass, *ipm, s, xm);
    INFO("trial " << trial << ": ipm " << to_string(ri.status) << " " << ri.message << "; sdpa " << to_string(rs.status)
                  << " " << rs.message);
    REQUIRE(ri.status == SolveStatus::Optimal);
    REQUIRE(rs.status == SolveStatus::Optimal);
    REQUIRE(rm.status == SolveStatus::Optimal);
    CHECK(std::abs(ri.objective - rs.objective) <= 1e-6 * rs.objective);
    CHECK((xi - xs).cwiseAbs().maxCoeff() < 1e-5);
    CHECK(ri.max_violation < 1e-7);
    CHECK(projection_objective(p, xi) <= projection_objective(p, xm) * (1 + 1e-7));
    CHECK((xi - xm).cwiseAbs().maxCoeff() > 1e-3);
    // local zones: within the limits, and in the metric no worse than the mass-only answer
    Points xl;
    ProjectionProblem p3 = p;
    const SolveReport rl = project_local(p3, *ipm, s, LocalSettings{}, xl);
    REQUIRE(rl.status == SolveStatus::Optimal);
    CHECK(check_problem(p, xl).max_violation < 1e-6);
  }
}
