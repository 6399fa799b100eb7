#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "engine/dynamics/energies.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/solvers/narain.hpp"

using namespace taut;

namespace {

// Elements from rest positions, through the engine's own builders (engine/projection/strain_problem.hpp).
ProjElement tri_from_rest(int i0, int i1, int i2, int aux, const Vec3& X0, const Vec3& X1, const Vec3& X2, double s_min,
                          double s_max, const Vec3& normal0) {
  return triangle_element(i0, i1, i2, aux, triangle_rest(X0, X1, X2).Dm_inv, normal0.normalized(), s_min, s_max);
}

ProjElement tet_from_rest(const std::array<int, 4>& v, const std::array<Vec3, 4>& X, double s_min, double s_max) {
  return tet_element(v, tet_rest(X[0], X[1], X[2], X[3]).Dm_inv, s_min, s_max);
}

// Adds a triangle's auxiliary vertex (target x0 + unit normal of the target triangle, small mass).
int add_aux(ProjectionProblem& p, const std::array<int, 3>& t, double mass) {
  const Vec3 a = p.target.row(t[0]), b = p.target.row(t[1]), c = p.target.row(t[2]);
  const int k = p.num_points();
  p.target.conservativeResize(k + 1, 3);
  p.target.row(k) = (a + (b - a).cross(c - a).normalized()).transpose();
  p.mass.conservativeResize(k + 1);
  p.mass[k] = mass;
  p.fixed.push_back(0);
  return k;
}

// An n x n grid of points on the unit square (z = 0), two triangles per cell with their auxiliary
// vertices, equal masses; targets = deform(rest).
template <class Deform>
ProjectionProblem sheet(int n, double s_min, double s_max, Deform deform) {
  ProjectionProblem p;
  const int np = n * n;
  Points X(np, 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) X.row(j * n + i) << double(i) / (n - 1), double(j) / (n - 1), 0.0;
  p.target.resize(np, 3);
  for (int k = 0; k < np; ++k) p.target.row(k) = deform(Vec3(X.row(k).transpose())).transpose();
  p.mass = Eigen::VectorXd::Constant(np, 1.0 / np);
  p.fixed.assign(np, 0);
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n, d = a + n + 1;
      for (const std::array<int, 3>& t : {std::array<int, 3>{a, b, d}, std::array<int, 3>{a, d, c}}) {
        const int aux = add_aux(p, t, 1e-3 / np);
        p.elements.push_back(
            tri_from_rest(t[0], t[1], t[2], aux, X.row(t[0]), X.row(t[1]), X.row(t[2]), s_min, s_max, Vec3::UnitZ()));
      }
    }
  return p;
}

bool is_aux(const ProjectionProblem& p, int i) {
  for (const auto& e : p.elements)
    if (e.triangle && e.v[3] == i) return true;
  return false;
}

}  // namespace

TEST_CASE("narain: the test's triangle element is the triangle's own gradient and area", "[narain]") {
  const Vec3 X0(0.1, 0.2, 0), X1(1.3, 0.1, 0), X2(0.4, 0.9, 0);
  const ProjElement e = tri_from_rest(0, 1, 2, 3, X0, X1, X2, 0.9, 1.1, Vec3::UnitZ());
  Points x(4, 3);
  x << 0.3, -0.2, 0.5, 1.9, 0.4, 0.1, 0.2, 1.1, -0.3, 0.7, 0.7, 1.4;
  const Mat3 F = element_F(e, x);
  const TriRest r = triangle_rest(X0, X1, X2);
  CHECK((F.leftCols<2>() - triangle_F(x.row(0), x.row(1), x.row(2), r.Dm_inv)).norm() < 1e-14);
  CHECK((F.col(2) - (x.row(3) - x.row(0)).transpose()).norm() < 1e-14);
  CHECK(0.5 / std::abs(e.G.block<2, 2>(1, 0).determinant()) == Approx(r.area).epsilon(1e-12));
}

TEST_CASE("narain: augmented Lagrangian gradient against finite differences", "[narain]") {
  // a stretched, sheared sheet with a fixed corner, a glue row and a tetrahedron on top
  ProjectionProblem p = sheet(
      4, 0.9, 1.1, [](const Vec3& X) { return Vec3(1.4 * X.x() + 0.2 * X.y(), 0.8 * X.y(), 0.1 * X.x() * X.y()); });
  p.fixed[0] = 1;
  const int apex = p.num_points();
  p.target.conservativeResize(apex + 1, 3);
  p.target.row(apex) << 0.2, 0.2, 0.5;
  p.mass.conservativeResize(apex + 1);
  p.mass[apex] = 0.1;
  p.fixed.push_back(0);
  p.elements.push_back(tet_from_rest(
      {0, 1, 4, apex}, {Vec3(0, 0, 0), Vec3(1.0 / 3, 0, 0), Vec3(0, 1.0 / 3, 0), Vec3(0, 0, 0.25)}, 0.8, 1.2));
  LinearRow row;
  row.terms = {{5, Vec3(0, 0, 1)}, {10, Vec3(0, 0, -1)}};
  row.lo = 0.05;
  row.hi = 0.1;
  p.rows.push_back(row);
  validate(p);

  narain::AugmentedLagrangian al(p, 1e3);
  const int n = al.num_unknowns();
  CHECK(n == 3 * (16 - 1 + 1));  // grid points less the fixed one, plus the apex; no auxiliary vertex
  std::vector<double> u(n), g(n), gh(n);
  al.gather(p.target, u.data());
  // multipliers from a step at a perturbed point, so that they take part
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.03, 0.03);
  for (double& v : u) v += jitter(rng);
  al.update_multipliers(u.data());
  int nonzero = 0;
  for (double l : al.multipliers()) nonzero += l != 0.0;
  CHECK(nonzero > 0);
  for (double& v : u) v += jitter(rng);

  al.evaluate(u.data(), g.data());
  const double h = 1e-6;
  double worst = 0, scale = 0;
  for (int k = 0; k < n; ++k) {
    std::vector<double> up = u, um = u;
    up[k] += h;
    um[k] -= h;
    const double fd = (al.evaluate(up.data(), gh.data()) - al.evaluate(um.data(), gh.data())) / (2 * h);
    worst = std::max(worst, std::abs(fd - g[k]));
    scale = std::max(scale, std::abs(g[k]));
  }
  INFO("largest gradient entry " << scale << ", largest difference " << worst);
  CHECK(scale > 1.0);
  CHECK(worst < 1e-5 * scale);  // central differences with h = 1e-6 on a piecewise smooth function
}

TEST_CASE("narain: one triangle stretched 1.5x converges to its projection", "[narain]") {
  // equilateral triangle, equal masses: the projection keeps the centroid and scales the stretched
  // direction to 1.1 (the second moment is isotropic, so clipping the singular value is optimal)
  const Vec3 X0(0, 0, 0), X1(1, 0, 0), X2(0.5, std::sqrt(3.0) / 2, 0);
  ProjectionProblem p;
  p.target.resize(3, 3);
  p.target << 1.5 * X0.transpose(), 1.5 * X1.transpose(), X2.x() * 1.5, X2.y(), 0.0;
  p.mass = Eigen::VectorXd::Ones(3);
  p.fixed.assign(3, 0);
  const int aux = add_aux(p, {0, 1, 2}, 1e-3);
  p.elements.push_back(tri_from_rest(0, 1, 2, aux, X0, X1, X2, 0.9, 1.1, Vec3::UnitZ()));

  Points expected = p.target;
  const double cx = p.target.topRows<3>().col(0).mean();
  for (int i = 0; i < 3; ++i) expected(i, 0) = cx + (1.1 / 1.5) * (p.target(i, 0) - cx);

  SolverSettings s;
  s.max_iterations = 2000;
  s.narain_inner = 50;
  s.tolerance = 1e-3;  // strain units: the AL with fixed mu meets the limits as its multipliers converge
  auto solver = make_narain_solver(s);
  CHECK(solver->name() == "narain");
  CHECK_FALSE(solver->uses_frames());
  Points x;
  const SolveReport r = solver->solve(p, x, false);
  INFO(r.message << " after " << r.iterations << " CG iterations");
  CHECK(r.solver == "narain");
  CHECK(r.status == SolveStatus::Optimal);
  CHECK(r.max_violation <= 1e-3);
  CHECK(r.iterations > 0);
  CHECK(r.iterations <= 2000);
  CHECK(r.rounds == 1);
  CHECK(r.flipped == 0);
  const ElementCheck ec = check_element(p.elements[0], x);
  CHECK(ec.sigma_max == Approx(1.1).margin(1e-3));
  CHECK(ec.sigma_min == Approx(1.0).margin(1e-3));
  CHECK((x.topRows<3>() - expected.topRows<3>()).cwiseAbs().maxCoeff() < 2e-3);
  CHECK(x.row(aux) == p.target.row(aux));  // the auxiliary vertex takes no part
  CHECK(r.objective == Approx(projection_objective(p, x)));
  REQUIRE(r.trace.size() >= 2);
  CHECK(r.trace.front().max_violation == Approx(0.4));
  CHECK(r.trace.back().max_violation == Approx(r.max_violation).margin(1e-12));
  for (size_t k = 1; k < r.trace.size(); ++k) CHECK(r.trace[k].wall_s >= r.trace[k - 1].wall_s);

  SECTION("a tight tolerance reaches the projection itself") {
    s.tolerance = 1e-8;
    s.max_iterations = 5000;
    const SolveReport t = make_narain_solver(s)->solve(p, x, false);
    INFO(t.message << " after " << t.iterations << " CG iterations");
    CHECK(t.status == SolveStatus::Optimal);
    CHECK((x.topRows<3>() - expected.topRows<3>()).cwiseAbs().maxCoeff() < 1e-6);
  }
}

TEST_CASE("narain: a sheet within its limits is left as it is", "[narain]") {
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const ProjectionProblem p =
      sheet(8, 0.9, 1.1, [&](const Vec3& X) { return Vec3(R * Vec3(1.05 * X.x(), 0.95 * X.y(), 0) + Vec3(3, -1, 2)); });
  Points x;
  const SolveReport r = make_narain_solver(SolverSettings{})->solve(p, x, false);
  CHECK(r.status == SolveStatus::Optimal);
  CHECK(r.iterations == 0);
  CHECK(r.max_violation == 0.0);
  CHECK(r.flipped == 0);
  REQUIRE(x.rows() == p.num_points());
  CHECK((x - p.target).cwiseAbs().maxCoeff() <= 1e-12);
  CHECK(r.objective <= 1e-24);
}

TEST_CASE("narain: ARCSim's caps on an 8x8 sheet stretched 2x", "[narain]") {
  ProjectionProblem p = sheet(8, 0.9, 1.1, [](const Vec3& X) { return Vec3(2.0 * X.x(), X.y(), 0); });
  p.fixed[0] = 1;    // a corner held (two would make it infeasible: 2 apart, at most 1.1 allowed)
  SolverSettings s;  // max_iterations 100, narain_inner 10, mu 1e3: ARCSim's
  REQUIRE(s.max_iterations == 100);
  REQUIRE(s.narain_inner == 10);
  Points x;
  const SolveReport r = make_narain_solver(s)->solve(p, x, false);
  INFO(to_string(r.status) << ": " << r.message << "; " << r.iterations << " CG iterations, violation "
                           << r.max_violation);
  CHECK(r.iterations > 0);
  CHECK(r.iterations <= 100);
  REQUIRE(x.rows() == p.num_points());
  CHECK(x.allFinite());
  const ProblemCheck c = check_problem(p, x);
  CHECK(r.max_violation == c.max_violation);
  CHECK(r.flipped == c.flipped);
  CHECK(r.objective == Approx(c.objective));
  // it must make real progress from 0.9, and with these caps it does not reach 1e-9
  CHECK(r.max_violation < 0.1);  // 0.016 seen
  if (r.max_violation > s.tolerance) {
    CHECK(r.status == SolveStatus::IterationLimit);
    CHECK(r.message.find("violation") != std::string::npos);
  } else {
    CHECK(r.status == SolveStatus::Optimal);
  }
  CHECK(r.max_violation > s.tolerance);  // the baseline's point: ARCSim's caps leave it outside the limits
  for (int i = 0; i < p.num_points(); ++i)
    if (p.fixed[i] || is_aux(p, i)) CHECK(x.row(i) == p.target.row(i));
  REQUIRE(r.trace.size() >= 2);
  CHECK(r.trace.size() <= size_t(r.iterations) + 1);  // the start, then at most one per CG iteration
  CHECK(r.trace.front().max_violation == Approx(0.9));
  CHECK(r.trace.back().max_violation == Approx(r.max_violation).margin(1e-12));
}

TEST_CASE("narain: a tetrahedron and a glue row", "[narain]") {
  ProjectionProblem p;
  const std::array<Vec3, 4> X = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  p.target.resize(5, 3);
  for (int a = 0; a < 4; ++a) p.target.row(a) = Vec3(1.3 * X[a].x(), 0.7 * X[a].y(), X[a].z()).transpose();
  p.target.row(4) << 3, 0, 0;
  p.mass = Eigen::VectorXd::Ones(5);
  p.fixed = {0, 0, 0, 0, 0};
  p.elements.push_back(tet_from_rest({0, 1, 2, 3}, X, 0.9, 1.1));
  LinearRow row;  // point 4 at least 0.5 above point 0
  row.terms = {{4, Vec3(0, 0, 1)}, {0, Vec3(0, 0, -1)}};
  row.lo = 0.5;
  p.rows.push_back(row);
  SolverSettings s;
  s.max_iterations = 3000;
  s.narain_inner = 50;
  s.tolerance = 1e-4;
  Points x;
  const SolveReport r = make_narain_solver(s)->solve(p, x, false);
  INFO(r.message << " after " << r.iterations << " CG iterations");
  CHECK(r.status == SolveStatus::Optimal);
  const ElementCheck ec = check_element(p.elements[0], x);
  CHECK(ec.sigma_max <= 1.1 + 1e-4);
  CHECK(ec.sigma_min >= 0.9 - 1e-4);
  CHECK(check_problem(p, x).max_row_violation <= 1e-4);
}

TEST_CASE("narain: a problem it cannot take gives the targets and NumericalFailure", "[narain]") {
  ProjectionProblem p = sheet(3, 0.9, 1.1, [](const Vec3& X) { return Vec3(2 * X); });
  SECTION("non-finite target") {
    p.target(4, 0) = std::nan("");
    Points x;
    const SolveReport r = make_narain_solver(SolverSettings{})->solve(p, x, false);
    CHECK(r.status == SolveStatus::NumericalFailure);
    CHECK(x.allFinite());
    CHECK_FALSE(r.message.empty());
  }
  SECTION("degenerate rest triangle") {
    p.elements[0].G.setZero();
    Points x;
    const SolveReport r = make_narain_solver(SolverSettings{})->solve(p, x, false);
    CHECK(r.status == SolveStatus::NumericalFailure);
    CHECK(x == p.target);
    CHECK(r.message.find("area") != std::string::npos);
  }
}

TEST_CASE("narain: a warm start begins from x: fixed points and auxiliary vertices from their targets", "[narain]") {
  const ProjectionProblem p = sheet(4, 0.9, 1.1, [](const Vec3& X) { return Vec3(2.0 * X.x(), X.y(), 0); });
  Points x = p.target;
  for (int i = 0; i < 16; ++i) x(i, 0) *= 0.5;  // the rest shape: within the limits
  for (int i = 16; i < p.num_points(); ++i) x.row(i) << 9, 9, 9;
  const Points warm = x;
  const SolveReport r = make_narain_solver(SolverSettings{})->solve(p, x, true);
  CHECK(r.status == SolveStatus::Optimal);
  CHECK(r.iterations == 0);
  CHECK(x.topRows(16) == warm.topRows(16));
  CHECK(x.bottomRows(p.num_points() - 16) == p.target.bottomRows(p.num_points() - 16));
}
