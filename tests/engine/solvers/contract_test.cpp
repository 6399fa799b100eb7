// Every strain solver of the registry (engine/registry.hpp) against the promises its entry makes:
// a feasible problem ends within its limits, an infeasible one is reported as such, nothing turns
// over, and the report's figures are those of the positions it returns. narain promises only the
// last (and that its positions are finite).
#include <catch2/catch.hpp>

#include "bench/fixtures.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/registry.hpp"

using namespace taut;

namespace {

// "within the limits": the violation of sigma a solve at tolerance 1e-8 may leave, with room for
// the auxiliary vertices' rounding; far below what any report or user would call a violation.
constexpr double kMet = 1e-6;

void check_report_is_remeasured(const ProjectionProblem& p, const SolveReport& r, const Points& x) {
  const ProblemCheck c = check_problem(p, x);
  CHECK(r.max_violation == Approx(c.max_violation).margin(1e-12));
  CHECK(r.flipped == c.flipped);
  CHECK(r.objective == Approx(c.objective).epsilon(1e-9));
}

}  // namespace

TEST_CASE("solver contract: each registered strain solver keeps the promises its entry makes", "[solvers]") {
  const int k = GENERATE(range(0, int(strain_solvers().size())));
  const StrainSolverEntry& e = strain_solvers()[k];
  const std::string name(e.name);
  INFO("solver " << name);
  SolverSettings s;
  s.max_rounds = 3;
  auto solver = make_solver(name, s);
  REQUIRE(solver->name() == name);

  SECTION("a feasible problem: a stretched corner") {
    const Model model = limited_sheet(6, 6, 0.95, 1.05);
    ProjectionProblem p = strain_problem(model, 0, model.X, stretched_corner(model), 0.01);
    REQUIRE(check_problem(p, p.target).max_violation > 0.1);
    Points x;
    const SolveReport r = project(p, *solver, s, x);
    INFO(r.message);
    REQUIRE(x.allFinite());
    check_report_is_remeasured(p, r, x);
    if (e.promises.meets_limits) {
      CHECK(r.status == SolveStatus::Optimal);
      CHECK(r.max_violation <= kMet);
    }
    if (e.promises.keeps_orientation) CHECK(r.flipped == 0);
  }
  SECTION("an infeasible problem: two corners pinned twice as far apart as the limits allow") {
    const Model model = limited_sheet(4, 4, 0.95, 1.05);
    ProjectionProblem p = pinned_apart(model);
    Points x;
    const SolveReport r = project(p, *solver, s, x);
    INFO(r.message);
    CHECK(x.allFinite());
    if (e.promises.reports_infeasible) CHECK(r.status == SolveStatus::Infeasible);
    if (e.promises.meets_limits) CHECK(r.status != SolveStatus::Optimal);
  }
}

TEST_CASE("registry: every name is made by its own entry and unknown names are refused", "[solvers]") {
  for (const StrainSolverEntry& e : strain_solvers()) CHECK(make_solver(std::string(e.name), {})->name() == e.name);
  CHECK_THROWS_AS(make_solver("nope", {}), std::invalid_argument);
  CollisionDef c;
  for (const ResponseEntry& e : collision_responses()) {
    c.response = std::string(e.name);
    CHECK(make_response(c) != nullptr);
  }
  c.response = "nope";
  CHECK_THROWS_AS(make_response(c), std::invalid_argument);
  for (const StrainModeEntry& e : strain_modes()) CHECK(strain_mode_name(e.mode) == e.name);
  CHECK(quoted_names({"a", "b", "c"}) == "\"a\", \"b\" or \"c\"");
}
