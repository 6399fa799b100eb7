// Local strain limiting: zones, their memory, glue rows, and when an infeasible zone grows.
#include <catch2/catch.hpp>

#include <limits>

#include "bench/fixtures.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/solvers/ipm.hpp"
#include "engine/solvers/local.hpp"

using namespace taut;

namespace {

// The whole problem's own projection of the candidate (global mode), which must end optimal.
Points whole_projection(const Model& model, const Points& cand, ProjectionSolver& solver, const SolverSettings& s) {
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  Points x;
  REQUIRE(project(p, solver, s, x).status == SolveStatus::Optimal);
  return x;
}

}  // namespace

TEST_CASE("projection: local mode ends within the limits and matches global on one zone", "[projection]") {
  // a sheet with one corner region stretched: local SL zones grow from the violating elements
  Model model = limited_sheet(12, 12, 0.95, 1.05);
  const Points cand = stretched_corner(model);
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  Points xl;
  int zones = 0;
  const SolveReport rl = project_local(p, *ipm, s, LocalSettings{}, xl, &zones);
  INFO(rl.message);
  REQUIRE(rl.status == SolveStatus::Optimal);
  CHECK(zones >= 1);
  const ProblemCheck c = check_problem(p, xl);
  CHECK(c.max_violation <= 10 * s.tolerance);  // LocalSettings::detect_factor x the tolerance
  CHECK(c.flipped == 0);
  // elements far from the stretched corner were never touched
  for (int i = 0; i < model.X.rows(); ++i)
    if (model.X(i, 0) < -0.3 && model.X(i, 1) < -0.3) CHECK((xl.row(i) - cand.row(i)).norm() == 0.0);
  // global mode finds an objective no larger (it may move everything)
  ProjectionProblem pg = strain_problem(model, 0, model.X, cand, 0.01);
  Points xg;
  const SolveReport rg = project(pg, *ipm, s, xg);
  REQUIRE(rg.status == SolveStatus::Optimal);
  CHECK(rg.objective <= rl.objective * (1 + 1e-6));
}

TEST_CASE("projection: local mode starts from the zones an earlier call grew", "[projection]") {
  // The stretched corner of the test above, solved twice: the first call grows its zone pass by
  // pass; the second, given the first one's zones, solves that zone at once and gets the same
  // positions. A remembered zone that no violation reaches is not solved.
  Model model = limited_sheet(12, 12, 0.95, 1.05);
  const Points cand = stretched_corner(model);
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  std::vector<char> zones;
  Points x1, x2;
  const SolveReport r1 = project_local(p, *ipm, s, LocalSettings{}, x1, nullptr, &zones);
  REQUIRE(r1.status == SolveStatus::Optimal);
  REQUIRE(r1.rounds > 1);
  REQUIRE(zones.size() == p.elements.size());
  // the far corner is untouched by the first call: remember a zone there too
  std::vector<char> far(p.elements.size(), 0);
  for (size_t k = 0; k < p.elements.size(); ++k) {
    bool inside = true;
    for (int a = 0; a < 3; ++a) {
      const int v = p.elements[k].v[a];
      inside = inside && model.X(v, 0) < -0.3 && model.X(v, 1) < -0.3;
    }
    far[k] = inside;
    if (inside) CHECK(zones[k] == 0);
  }
  std::vector<char> remembered = zones;
  for (size_t k = 0; k < far.size(); ++k) remembered[k] = remembered[k] || far[k];
  const SolveReport r2 = project_local(p, *ipm, s, LocalSettings{}, x2, nullptr, &remembered);
  INFO(r2.message);
  REQUIRE(r2.status == SolveStatus::Optimal);
  CHECK(r2.rounds == 1);
  CHECK(r2.iterations < r1.iterations);
  // the same zone with the same held points is the same problem, solved again
  CHECK((x2 - x1).cwiseAbs().maxCoeff() == 0.0);
  for (int i = 0; i < model.X.rows(); ++i)
    if (model.X(i, 0) < -0.3 && model.X(i, 1) < -0.3) CHECK((x2.row(i) - cand.row(i)).norm() == 0.0);
}

TEST_CASE("projection: local mode solves a violated glue row among elements within their limits", "[projection]") {
  // the sheet at rest meets its limits; a glue row asks two neighbouring vertices to be 2% further
  // apart, which the limits allow: local mode must grow a zone from the row alone
  Model model = limited_sheet(6, 6, 0.95, 1.05);
  ProjectionProblem p = strain_problem(model, 0, model.X, model.X, 0.01);
  const int i = 3 * 7 + 3, j = i + 1;  // vertex (3, 3) and its neighbour along x
  const Vec3 n = Vec3::UnitX();
  const double rest = n.dot((model.X.row(i) - model.X.row(j)).transpose());
  p.rows.push_back(glue_row(i, j, n, rest - 0.02 / 6, rest - 0.01 / 6));
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  Points x;
  int zones = 0;
  const SolveReport r = project_local(p, *ipm, s, LocalSettings{}, x, &zones);
  INFO(r.message);
  REQUIRE(r.status == SolveStatus::Optimal);
  CHECK(zones >= 1);
  const ProblemCheck c = check_problem(p, x);
  CHECK(c.max_row_violation <= 10 * s.tolerance);
  CHECK(c.max_violation <= 10 * s.tolerance);
  CHECK(c.flipped == 0);
}

TEST_CASE("projection: local mode grows an infeasible zone whose held points are what make it so", "[projection]") {
  // An 8x8 sheet at rest. A row asks vertices i and j, neighbours along x, to be 4% further apart
  // (the limits allow 5%); two more rows hold i at its distance from k, and j at its distance
  // from m, with k and m at the ends of that grid line. The first zone (around i and j) holds k
  // and m where they are, so it is infeasible; grown, k and m move with i and j and it is not.
  Model model = limited_sheet(8, 8, 0.95, 1.05);
  ProjectionProblem p = strain_problem(model, 0, model.X, model.X, 0.01);
  const int i = 4 * 9 + 4, j = i + 1, k = 4 * 9, m = 4 * 9 + 8;  // (4, 4), (5, 4), (0, 4), (8, 4)
  const Vec3 n = Vec3::UnitX();
  auto along = [&](int a, int b) { return n.dot((model.X.row(a) - model.X.row(b)).transpose()); };
  const double h = -along(i, j), band = 1e-6;
  p.rows.push_back(glue_row(i, j, n, -std::numeric_limits<double>::infinity(), -1.04 * h));
  p.rows.push_back(glue_row(i, k, n, along(i, k) - band, along(i, k) + band));
  p.rows.push_back(glue_row(j, m, n, along(j, m) - band, along(j, m) + band));
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  Points x;
  const SolveReport r = project_local(p, *ipm, s, LocalSettings{}, x);
  INFO(r.message);
  REQUIRE(r.status == SolveStatus::Optimal);
  const ProblemCheck c = check_problem(p, x);
  CHECK(c.max_row_violation <= 10 * s.tolerance);
  CHECK(c.max_violation <= 10 * s.tolerance);  // LocalSettings::detect_factor x the tolerance
  // growth is what made it feasible: with none (no share of a force reaches 2), the first zone
  // is infeasible
  LocalSettings never;
  never.held_force_share = 2.0;
  CHECK(project_local(p, *ipm, s, never, x).status == SolveStatus::Infeasible);
}

TEST_CASE("projection: local mode does not grow a zone whose infeasibility is its own", "[projection]") {
  // A glue row asks two neighbouring vertices to be twice their rest distance apart; the strain
  // limits (at most 1.05) forbid that whatever the rest of the sheet does. A second, slack row
  // ties i to the far corner k, so the zone holds k. The certificate of infeasibility puts no
  // force on k, so the first pass says so (before, the zone grew ring by ring until it held the
  // whole sheet).
  Model model = limited_sheet(6, 6, 0.95, 1.05);
  ProjectionProblem p = strain_problem(model, 0, model.X, model.X, 0.01);
  const int i = 3 * 7 + 3, j = i + 1, k = 0;  // vertices (3, 3), (4, 3) and (0, 0)
  const Vec3 n = Vec3::UnitX();
  auto along = [&](int a, int b) { return n.dot((model.X.row(a) - model.X.row(b)).transpose()); };
  p.rows.push_back(glue_row(i, j, n, -std::numeric_limits<double>::infinity(), 2 * along(i, j)));
  p.rows.push_back(glue_row(i, k, n, along(i, k) - 0.2, along(i, k) + 0.2));
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  Points x;
  const SolveReport r = project_local(p, *ipm, s, LocalSettings{}, x);
  INFO(r.message);
  CHECK(r.status == SolveStatus::Infeasible);
  CHECK(r.rounds == 1);
  CHECK(x.allFinite());
  // growing whenever anything is held (a share of 0) takes more passes to the same answer
  LocalSettings always;
  always.held_force_share = 0.0;
  const SolveReport ra = project_local(p, *ipm, s, always, x);
  CHECK(ra.status == SolveStatus::Infeasible);
  CHECK(ra.rounds > 1);
}

TEST_CASE("projection: auto mode stays local on a small violation and goes global on a large one", "[projection]") {
  // auto is exactly local or exactly global (the same solves from the targets), never a mixture
  Model model = limited_sheet(24, 24, 0.95, 1.05);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  LocalSettings automatic;
  automatic.auto_global = true;
  SECTION("a small corner stretched 10%: local") {
    Points cand = model.X;
    for (int i = 0; i < cand.rows(); ++i)
      if (model.X(i, 0) > 0.35 && model.X(i, 1) > 0.35) cand(i, 0) += 0.1 * (model.X(i, 0) - 0.35);
    ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
    Points xa, xl;
    LocalOutcome oc;
    const SolveReport ra = project_local(p, *ipm, s, automatic, xa, nullptr, nullptr, &oc);
    INFO(ra.message);
    REQUIRE(ra.status == SolveStatus::Optimal);
    INFO(oc.why_global);
    CHECK_FALSE(oc.went_global);
    CHECK(oc.zones >= 1);
    CHECK(oc.work > 0);
    ProjectionProblem pl = strain_problem(model, 0, model.X, cand, 0.01);
    const SolveReport rl = project_local(pl, *ipm, s, LocalSettings{}, xl);
    REQUIRE(rl.status == SolveStatus::Optimal);
    CHECK((xa - xl).cwiseAbs().maxCoeff() == 0.0);
  }
  SECTION("the whole sheet stretched: global at once, from the first pass's coverage") {
    const Points cand = scaled(model.X, 1.2, 1.0);
    ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
    Points xa, xg;
    LocalOutcome oc;
    const SolveReport ra = project_local(p, *ipm, s, automatic, xa, nullptr, nullptr, &oc);
    REQUIRE(ra.status == SolveStatus::Optimal);
    CHECK(oc.went_global);
    CHECK(oc.zones == 0);  // no zone was solved before the switch
    CHECK(oc.why_global.find("cover") != std::string::npos);
    CHECK(oc.global_iterations == ra.iterations);
    ProjectionProblem pg = strain_problem(model, 0, model.X, cand, 0.01);
    const SolveReport rg = project(pg, *ipm, s, xg);
    REQUIRE(rg.status == SolveStatus::Optimal);
    CHECK((xa - xg).cwiseAbs().maxCoeff() == 0.0);
  }
  SECTION("zones that cost more than the estimate of a global projection: global, their work counted") {
    const Points cand = stretched_corner(model);  // 30% over a ninth of the sheet
    ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
    LocalSettings cheap_global = automatic;
    cheap_global.global_iterations = 1;  // a global projection estimated at one iteration
    cheap_global.global_work = 0.01;     // local may spend 1% of that
    Points xa;
    LocalOutcome oc;
    const SolveReport ra = project_local(p, *ipm, s, cheap_global, xa, nullptr, nullptr, &oc);
    REQUIRE(ra.status == SolveStatus::Optimal);
    CHECK(oc.went_global);
    CHECK(oc.zones >= 1);
    CHECK(oc.why_global.find("element-iterations") != std::string::npos);
    CHECK(ra.iterations > oc.global_iterations);  // the zones' iterations are in the total
    CHECK(check_problem(p, xa).max_violation <= 10 * s.tolerance);
  }
}

TEST_CASE("projection: local passes that run out finish with the whole problem where asked", "[projection]") {
  // One pass of one ring cannot settle a corner stretched 30% over a ninth of a 24 x 24 sheet: the
  // zone's border still breaks the limits (iteration_limit). With whole_when_exhausted the call
  // projects the whole problem and keeps its optimal answer, which meets every limit.
  Model model = limited_sheet(24, 24, 0.95, 1.05);
  const Points cand = stretched_corner(model);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  LocalSettings short_passes;
  short_passes.max_passes = 1;
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  Points xl;
  LocalOutcome ol;
  const SolveReport rl = project_local(p, *ipm, s, short_passes, xl, nullptr, nullptr, &ol);
  REQUIRE(rl.status == SolveStatus::IterationLimit);
  CHECK(check_problem(p, xl).max_violation > 10 * s.tolerance);  // the case this is for
  CHECK_FALSE(ol.whole_finish);

  LocalSettings finish = short_passes;
  finish.whole_when_exhausted = true;
  ProjectionProblem pw = strain_problem(model, 0, model.X, cand, 0.01);
  Points xw;
  LocalOutcome ow;
  const SolveReport rw = project_local(pw, *ipm, s, finish, xw, nullptr, nullptr, &ow);
  INFO(rw.message);
  REQUIRE(rw.status == SolveStatus::Optimal);
  CHECK(ow.whole_finish);
  CHECK(ow.whole_kept);
  CHECK(rw.iterations > ow.global_iterations);  // the pass's zone iterations are counted too
  const ProblemCheck c = check_problem(pw, xw);
  CHECK(c.max_violation <= 10 * s.tolerance);  // as local mode's own detection (detect_factor)
  CHECK(c.flipped == 0);
  // the answer is the whole problem's own projection
  CHECK((xw - whole_projection(model, cand, *ipm, s)).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("projection: local mode projects the whole problem at once where asked", "[projection]") {
  // With whole_at_once (sdp, once a call of the step ran out of passes) the call starts with the
  // whole problem's projection and keeps its optimal answer: no zone is solved, and the answer is
  // the whole problem's own.
  Model model = limited_sheet(24, 24, 0.95, 1.05);
  const Points cand = stretched_corner(model);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  LocalSettings at_once;
  at_once.whole_at_once = true;
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  Points xw;
  int zones = -1;
  LocalOutcome ow;
  const SolveReport rw = project_local(p, *ipm, s, at_once, xw, &zones, nullptr, &ow);
  INFO(rw.message);
  REQUIRE(rw.status == SolveStatus::Optimal);
  CHECK(ow.whole_at_once);
  CHECK(zones == 0);
  CHECK(rw.iterations == ow.global_iterations);
  CHECK((xw - whole_projection(model, cand, *ipm, s)).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("projection: local mode defers frame rounds until its zones stop growing", "[projection]") {
  // A corner of a 24 x 24 sheet stretched 30%: zones grow over several passes. With deferred
  // rounds (the default) each pass solves its zones in one frame round and the zones solved get
  // their rounds once, at the end, instead of every zone spending rounds on an answer that the
  // next pass's larger zone replaces. Both answers meet the limits; they are stationary points of
  // the same rounds, so their objectives agree to about the rounds' tolerance (1e-3, relative:
  // a round that gains less stops them), not exactly.
  Model model = limited_sheet(24, 24, 0.95, 1.05);
  const Points cand = stretched_corner(model);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  LocalSettings eager;
  eager.defer_rounds = false;
  ProjectionProblem pe = strain_problem(model, 0, model.X, cand, 0.01);
  ProjectionProblem pd = strain_problem(model, 0, model.X, cand, 0.01);
  Points xe, xd;
  const SolveReport re = project_local(pe, *ipm, s, eager, xe);
  const SolveReport rd = project_local(pd, *ipm, s, LocalSettings{}, xd);
  INFO(re.message << " / " << rd.message);
  REQUIRE(re.status == SolveStatus::Optimal);
  REQUIRE(rd.status == SolveStatus::Optimal);
  REQUIRE(re.rounds > 2);  // zones grew over passes: the case this is for
  for (const auto& [p, x] : {std::pair{&pe, &xe}, std::pair{&pd, &xd}}) {
    const ProblemCheck c = check_problem(*p, *x);
    CHECK(c.max_violation <= 10 * s.tolerance);  // local mode's own detection (detect_factor)
    CHECK(c.flipped == 0);
  }
  CHECK(rd.iterations < re.iterations);
  CHECK(std::abs(rd.objective - re.objective) <= 1e-3 * re.objective);

  // The deferred rounds are priced, like project()'s (solver.hpp, frame_round_gain), by the duals
  // and frames each element's last zone solve left: a group whose round is priced below
  // round_tolerance is not solved again. So fewer iterations than without the price, the same
  // limits, and an objective within the tolerance of the unpriced rounds' (the priced-out round
  // would have gained less than that, up to the price's margin).
  SolverSettings unpriced = s;
  unpriced.price_rounds = false;
  auto ipm_u = make_ipm_solver(unpriced);
  ProjectionProblem pu = strain_problem(model, 0, model.X, cand, 0.01);
  Points xu;
  const SolveReport ru = project_local(pu, *ipm_u, unpriced, LocalSettings{}, xu);
  REQUIRE(ru.status == SolveStatus::Optimal);
  INFO("iterations " << rd.iterations << " priced, " << ru.iterations << " not; objectives " << rd.objective << ", "
                     << ru.objective);
  CHECK(rd.iterations < ru.iterations);  // (this case has a group priced out)
  CHECK(std::abs(rd.objective - ru.objective) <= 1e-3 * ru.objective);
}
