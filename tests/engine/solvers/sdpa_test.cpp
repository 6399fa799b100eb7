#include <catch2/catch.hpp>

#include <cmath>

#include "engine/dynamics/energies.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/solvers/sdpa.hpp"

using namespace taut;

namespace {

// A tetrahedron element on rest positions X (the engine's builder), with frame R.
ProjElement tet_from_rest(const Points& X, std::array<int, 4> v, double s_min, double s_max, const Mat3& frame) {
  ProjElement e = tet_element(v, tet_rest(X.row(v[0]), X.row(v[1]), X.row(v[2]), X.row(v[3])).Dm_inv, s_min, s_max);
  e.frame = frame;
  return e;
}

// A deliberately irregular tetrahedron, about unit size.
Points rest_tet() {
  Points X(4, 3);
  X << 0, 0, 0,     //
      1, 0, 0,      //
      0.2, 0.9, 0,  //
      0.3, 0.2, 0.8;
  return X;
}

SolverSettings settings() {
  SolverSettings s;
  s.tolerance = 1e-9;
  s.max_iterations = 100;
  return s;
}

// The tetrahedron deformed by `scale` (and rotated by R) about its mass-weighted centroid, and
// moved; projected onto limits [0.9, 1.1] with frame R. Any four points are an affine image
// x_a = c + F Y_a of the rest tetrahedron (Y_a about the mass-weighted centroid), and then the
// objective is M |c - c*|^2 + tr((F - scale R) S (F - scale R)^T) with S = sum m_a Y_a Y_a^T >= 0.
// At F = clamp(scale) R minus its gradient is 2 (scale - clamp) R S, which lies in the normal cone
// of the active LMI (sigma_max <= 1.1 for a stretch: {R W, W >= 0}; sym(R^T F) >= 0.9 I for a
// compression: {-R W, W >= 0}) whatever S is: so the optimum is x_a = c* + clamp(scale) R Y_a
// with objective (scale - clamp)^2 sum m_a |Y_a|^2.
void check_uniform(double scale, double expect_scale, const Mat3& R, const Vec3& masses3, double m3) {
  const Points X = rest_tet();
  ProjectionProblem p;
  p.mass.resize(4);
  p.mass << masses3[0], masses3[1], masses3[2], m3;
  p.fixed.assign(4, 0);
  const Vec3 xbar = (p.mass.transpose() * X).transpose() / p.mass.sum();
  const Vec3 shift(0.3, -0.2, 0.1);
  p.target.resize(4, 3);
  Points expect(4, 3);
  double sum_mY2 = 0;
  for (int a = 0; a < 4; ++a) {
    const Vec3 Y = X.row(a).transpose() - xbar;
    p.target.row(a) = (xbar + shift + scale * R * Y).transpose();
    expect.row(a) = (xbar + shift + expect_scale * R * Y).transpose();
    sum_mY2 += p.mass[a] * Y.squaredNorm();
  }
  p.elements.push_back(tet_from_rest(X, {0, 1, 2, 3}, 0.9, 1.1, R));

  auto solver = make_sdpa_solver(settings());
  Points x;
  const SolveReport r = solver->solve(p, x, false);
  INFO(r.message);
  REQUIRE(r.status == SolveStatus::Optimal);
  CHECK(r.solver == "sdpa");
  CHECK(r.message.find("pdOPT") != std::string::npos);
  CHECK(r.iterations > 0);
  REQUIRE(r.trace.size() >= 1);
  // positions: absolute, on a tetrahedron of unit size (1e-5 of its edge length)
  CHECK((x - expect).cwiseAbs().maxCoeff() < 1e-5);
  // objective: relative, recomputed from the positions
  const double objective = (scale - expect_scale) * (scale - expect_scale) * sum_mY2;
  CHECK(r.objective == Approx(objective).epsilon(1e-6));
  // strain: at the limit to within the position tolerance's effect on F (G ~ 2 per unit length)
  CHECK(r.max_violation < 1e-5);
  CHECK(r.flipped == 0);
}

}  // namespace

TEST_CASE("sdpa: name, frames, nothing to do", "[sdpa]") {
  auto solver = make_sdpa_solver(settings());
  CHECK(solver->name() == "sdpa");
  CHECK(solver->uses_frames());

  // a tetrahedron already within its limits: no motion at all (objective exactly 0 is too much
  // to ask of an interior point method: 1e-12 in squared metres, far below the other tests)
  ProjectionProblem p;
  p.mass = Eigen::VectorXd::Ones(4);
  p.fixed.assign(4, 0);
  p.target = rest_tet();
  p.elements.push_back(tet_from_rest(p.target, {0, 1, 2, 3}, 0.9, 1.1, Mat3::Identity()));
  Points x;
  SolveReport r = solver->solve(p, x, false);
  INFO(r.message);
  CHECK(r.status == SolveStatus::Optimal);
  CHECK(r.objective < 1e-12);
  CHECK(r.max_violation == 0);

  // no constraint names a free point: the targets, exactly, without calling SDPA
  p.elements.clear();
  r = solver->solve(p, x, false);
  CHECK(r.status == SolveStatus::Optimal);
  CHECK(r.iterations == 0);
  CHECK(x == p.target);
}

TEST_CASE("sdpa: a tetrahedron stretched by 1.5 comes back to 1.1", "[sdpa]") {
  SECTION("equal masses, frame identity") { check_uniform(1.5, 1.1, Mat3::Identity(), Vec3(0.5, 0.5, 0.5), 0.5); }
  SECTION("unequal masses, rotated, frame = the rotation") {
    const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
    check_uniform(1.5, 1.1, R, Vec3(1.0, 2.0, 0.5), 3.0);
  }
}

TEST_CASE("sdpa: a tetrahedron compressed to 0.5 comes back to 0.9", "[sdpa]") {
  SECTION("equal masses, frame identity") { check_uniform(0.5, 0.9, Mat3::Identity(), Vec3(0.5, 0.5, 0.5), 0.5); }
  SECTION("unequal masses, rotated, frame = the rotation") {
    const Mat3 R = Eigen::AngleAxisd(-1.2, Vec3(0, 1, 1).normalized()).toRotationMatrix();
    check_uniform(0.5, 0.9, R, Vec3(1.0, 2.0, 0.5), 3.0);
  }
}

TEST_CASE("sdpa: a glue row pulls two points apart", "[sdpa]") {
  // Points 0 and 1 with lo <= n.(x0 - x1) <= hi and n.(x0* - x1*) = 0.2 < lo = 0.5, r = 0.3.
  // Least motion: d0 = r n / (m0 (1/m0 + 1/m1)), d1 = -r n / (m1 (1/m0 + 1/m1)), objective
  // r^2 / (1/m0 + 1/m1). Point 2 is free but in no row and stays where it is; a second row,
  // satisfied at the targets and at the optimum, must not move anything.
  const Vec3 nrm = Vec3(1, 2, 2) / 3.0;
  ProjectionProblem p;
  p.target.resize(3, 3);
  p.target.row(0) = Vec3(0.1, 0.0, 0.3).transpose();
  p.target.row(1) = (p.target.row(0).transpose() - 0.2 * nrm + Vec3(0.2, -0.1, 0).cross(nrm)).transpose();
  p.target.row(2) = Vec3(5, 5, 5).transpose();
  p.mass.resize(3);
  p.mass << 1.0, 3.0, 2.0;
  p.fixed.assign(3, 0);
  LinearRow glue;
  glue.terms = {{0, nrm}, {1, -nrm}};
  glue.lo = 0.5;
  glue.hi = 1.0;
  glue.label = "glue 0";
  p.rows.push_back(glue);
  LinearRow slack;
  slack.terms = {{1, Vec3(0, 0, 1)}};
  slack.hi = p.target(1, 2) + 10.0;
  p.rows.push_back(slack);

  const double r = 0.3;
  SECTION("both points free") {
    const double inv = 1 / p.mass[0] + 1 / p.mass[1];
    Points x;
    const SolveReport rep = make_sdpa_solver(settings())->solve(p, x, false);
    INFO(rep.message);
    REQUIRE(rep.status == SolveStatus::Optimal);
    // positions: absolute, metres, on offsets of 0.1 to 0.3
    CHECK((x.row(0) - p.target.row(0) - (r / (p.mass[0] * inv)) * nrm.transpose()).norm() < 1e-6);
    CHECK((x.row(1) - p.target.row(1) + (r / (p.mass[1] * inv)) * nrm.transpose()).norm() < 1e-6);
    CHECK((x.row(2) - p.target.row(2)).norm() == 0.0);
    // objective: relative
    CHECK(rep.objective == Approx(r * r / inv).epsilon(1e-6));
    CHECK(check_problem(p, x).max_row_violation < 1e-7);
  }
  SECTION("point 1 fixed") {
    p.fixed[1] = 1;
    Points x;
    const SolveReport rep = make_sdpa_solver(settings())->solve(p, x, false);
    INFO(rep.message);
    REQUIRE(rep.status == SolveStatus::Optimal);
    CHECK((x.row(0) - p.target.row(0) - r * nrm.transpose()).norm() < 1e-6);
    CHECK(x.row(1) == p.target.row(1));
    CHECK(rep.objective == Approx(r * r * p.mass[0]).epsilon(1e-6));
  }
}

TEST_CASE("sdpa: constraints that cannot be met are infeasible", "[sdpa]") {
  // Three points fixed at a 2x stretch: the edges between them are twice their rest length, so
  // sigma_max(F) >= 2 > 1.1 wherever the free point goes. Infeasible, and x keeps the targets.
  const Points X = rest_tet();
  ProjectionProblem p;
  p.mass = Eigen::VectorXd::Ones(4);
  p.target = 2.0 * X;
  p.fixed = {1, 1, 1, 0};
  p.elements.push_back(tet_from_rest(X, {0, 1, 2, 3}, 0.9, 1.1, Mat3::Identity()));
  auto solver = make_sdpa_solver(settings());
  Points x;
  SECTION("one free point: SDPA detects it") {
    const SolveReport r = solver->solve(p, x, false);
    INFO(r.message);
    CHECK(r.status == SolveStatus::Infeasible);
    CHECK(r.message.find("SDPA phase") != std::string::npos);
    CHECK(x == p.target);
  }
  SECTION("no free point: found before SDPA, the element named") {
    p.fixed[3] = 1;
    const SolveReport r = solver->solve(p, x, false);
    CHECK(r.status == SolveStatus::Infeasible);
    CHECK(r.iterations == 0);
    CHECK(r.offending == std::vector<int>{0});
    CHECK(x == p.target);
  }
}
