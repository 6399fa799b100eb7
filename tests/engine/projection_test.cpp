// The projection problem, Kovalsky frames, the ipm solver against SDPA, infeasibility, flips,
// local mode and a strain-limited cloth in the step (issue: strain limiting by SDP).
#include <catch2/catch.hpp>

#include <omp.h>

#include <limits>
#include <random>

#include "engine/dynamics/energies.hpp"
#include "engine/projection/strain.hpp"
#include "engine/sim.hpp"
#include "engine/solvers/ipm.hpp"
#include "engine/solvers/local.hpp"
#include "engine/solvers/sdpa.hpp"
#include "engine/step/step.hpp"

using namespace taut;

namespace {

Model sheet_model(int nx, int ny, double lo, double hi, double w = 1.0, double h = 1.0) {
  SimDef d;
  MaterialDef m;
  m.name = "cloth";
  m.cloth.density = 1.0;
  m.strain_limits = std::array<double, 2>{lo, hi};
  d.materials.push_back(m);
  MeshDef md;
  md.name = "sheet";
  md.grid.size = {w, h};
  md.grid.resolution = {nx, ny};
  md.grid.plane = Plane::XY;
  d.meshes.push_back(md);
  return build_model(d);
}

// Rest positions scaled by (sx, sy) about the centre.
Points scaled(const Points& X, double sx, double sy) {
  Points x = X;
  const Vec3 c = X.colwise().mean();
  for (int i = 0; i < x.rows(); ++i) {
    x(i, 0) = c[0] + sx * (X(i, 0) - c[0]);
    x(i, 1) = c[1] + sy * (X(i, 1) - c[1]);
  }
  return x;
}

SolverSettings one_round(double tol = 1e-9) {
  SolverSettings s;
  s.tolerance = tol;
  s.max_rounds = 1;
  return s;
}

// A 12x12 sheet whose corner region x, y > 0.2 is stretched by 30% along x.
Points stretched_corner(const Model& model) {
  Points cand = model.X;
  for (int i = 0; i < cand.rows(); ++i)
    if (model.X(i, 0) > 0.2 && model.X(i, 1) > 0.2) cand(i, 0) += 0.3 * (model.X(i, 0) - 0.2);
  return cand;
}

// Two opposite corners of a 4x4 sheet with limits [0.95, 1.05] pinned twice as far apart as at
// rest, everything moved `offset` metres along x: no placement of the rest keeps every triangle
// within its limits.
ProjectionProblem pinned_apart(const Model& model, double offset = 0.0) {
  Points cand = model.X, start = model.X;
  const int a = 0, b = int(model.X.rows()) - 1;
  const Vec3 c = model.X.colwise().mean();
  for (int v : {a, b}) cand.row(v) = (c + 2.0 * (model.X.row(v).transpose() - c)).transpose();
  for (Points* q : {&cand, &start}) q->col(0).array() += offset;
  ProjectionProblem p = strain_problem(model, 0, start, cand, 0.01);
  p.fixed[a] = p.fixed[b] = 1;
  return p;
}

}  // namespace

TEST_CASE("projection: F is linear in the points and matches the direct computation", "[projection]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Points x(8, 3);
  for (int i = 0; i < x.rows(); ++i) x.row(i) << u(rng), u(rng), u(rng);
  // triangle: the first two columns are the triangle's own gradient, the third x_aux - x_0
  const TriRest tr = triangle_rest(Vec3(0, 0, 0), Vec3(1, 0.1, 0), Vec3(0.2, 0.8, 0.1));
  const ProjElement t = triangle_element(0, 1, 2, 3, tr.Dm_inv, Vec3::UnitZ(), 0.9, 1.1);
  const Mat3 Ft = element_F(t, x);
  const Mat32 F2 = triangle_F(x.row(0), x.row(1), x.row(2), tr.Dm_inv);
  CHECK((Ft.leftCols<2>() - F2).norm() < 1e-13);
  CHECK((Ft.col(2) - (x.row(3) - x.row(0)).transpose()).norm() < 1e-13);
  // tetrahedron
  const TetRest te = tet_rest(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.1, 1, 0), Vec3(0.2, 0.3, 0.9));
  const ProjElement k = tet_element({4, 5, 6, 7}, te.Dm_inv, 0.9, 1.1);
  CHECK((element_F(k, x) - tet_F(x.row(4), x.row(5), x.row(6), x.row(7), te.Dm_inv)).norm() < 1e-13);
  // linear (no constant part): F(a x + b y) = a F(x) + b F(y)
  Points y = Points::Random(8, 3);
  const double a = 0.7, b = -1.3;
  for (const ProjElement* e : {&t, &k})
    CHECK((element_F(*e, Points(a * x + b * y)) - (a * element_F(*e, x) + b * element_F(*e, y))).norm() < 1e-12);
}

TEST_CASE("projection: Kovalsky frames are rotations, with the reflection removed", "[projection]") {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    Mat3 F;
    for (int i = 0; i < 9; ++i) F.data()[i] = n(rng);
    const Mat3 R = polar_rotation(F);
    CHECK((R.transpose() * R - Mat3::Identity()).norm() < 1e-12);
    CHECK(R.determinant() == Approx(1.0).margin(1e-12));
    if (F.determinant() > 0) {
      // the polar factor: R^T F symmetric positive definite
      const Mat3 S = R.transpose() * F;
      CHECK((S - S.transpose()).norm() < 1e-10);
      CHECK(Eigen::SelfAdjointEigenSolver<Mat3>(S).eigenvalues().minCoeff() > 0);
    }
  }
}

TEST_CASE("projection: ipm and sdpa agree on random small problems", "[projection][sdpa]") {
  // Triangles (with auxiliary vertices), tetrahedra, pinned points and glue rows; targets perturbed
  // at random. One frame round so that both solve the same convex problem. Tolerances: the
  // objective to 1e-6 relative and every position to 1e-5 (both solvers stop at about 1e-8 relative
  // gap, so their optima differ by much less than that).
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 6; ++trial) {
    ProjectionProblem p;
    const bool solid = trial % 2 == 1;
    Model model = [&] {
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
    }();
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
  }
}

TEST_CASE("projection: pins that force a strain beyond the limits are infeasible", "[projection]") {
  Model model = sheet_model(4, 4, 0.95, 1.05);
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
  Model model = sheet_model(4, 4, 0.95, 1.05);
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
  Model model = sheet_model(20, 10, 0.99, 1.01, 2.0, 1.0);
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
  Model model = sheet_model(20, 10, 0.99, 1.01, 2.0, 1.0);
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

TEST_CASE("projection: local mode ends within the limits and matches global on one zone", "[projection]") {
  // a sheet with one corner region stretched: local SL zones grow from the violating elements
  Model model = sheet_model(12, 12, 0.95, 1.05);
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
  Model model = sheet_model(12, 12, 0.95, 1.05);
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
  Model model = sheet_model(6, 6, 0.95, 1.05);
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
  Model model = sheet_model(8, 8, 0.95, 1.05);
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
  Model model = sheet_model(6, 6, 0.95, 1.05);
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

// A soft 8x8 cloth (stretch 50 N/m: gravity alone would stretch it beyond 5%) hanging by its two
// corners at z = +0.5 (vertices 72 and 80), with strain limits [lo, hi].
static SimDef hanging_cloth_def(double lo, double hi, double shear) {
  SimDef d;
  MaterialDef m;
  m.name = "cotton";
  m.cloth.stretch = 50.0;
  m.cloth.shear = shear;
  m.damping.mass = 0.1;
  m.strain_limits = std::array<double, 2>{lo, hi};
  d.materials.push_back(m);
  MeshDef md;
  md.name = "cloth";
  md.grid.resolution = {8, 8};
  md.grid.plane = Plane::XZ;
  md.grid.center = Vec3(0, 1, 0);
  d.meshes.push_back(md);
  PinDef pin;
  pin.name = "corners";
  pin.vertices = {72, 80};
  d.pins.push_back(pin);
  d.dt = 0.01;
  return d;
}

TEST_CASE("projection: a strain-limited hanging cloth stays within its limits at every step", "[projection][step]") {
  const SimDef d = hanging_cloth_def(0.95, 1.05, 5.0);
  Model model = build_model(d);
  State st = initial_state(model);
  Stepper stepper(model);
  const auto names = stepper.stage_names();
  CHECK(std::find(names.begin(), names.end(), "strain") != names.end());
  int projected = 0;
  for (int k = 0; k < 40; ++k) {
    const StepReport r = stepper.step(model, st);
    REQUIRE(r.limiting.active);
    REQUIRE(r.limiting.status == SolveStatus::Optimal);
    projected += r.limiting.iterations > 0 ? 1 : 0;
    REQUIRE(r.strain.max_violation.has_value());
    // measured on the step's final positions by the step's own strain measure
    CHECK(*r.strain.max_violation < 1e-6);
    CHECK(r.strain.flipped == 0);
  }
  CHECK(projected > 0);  // the limits were active, not trivially met
}

TEST_CASE("projection: glue holds two vertices of a strain-limited cloth apart at every step", "[projection][step]") {
  // the free bottom corners of a cloth hanging by its top corners, glued so that their x
  // separation stays in [0.95, 0.97] m: they start 1.0 apart, so the glue pulls them in at once
  SimDef d = hanging_cloth_def(0.9, 1.1, ClothParams{}.shear);
  GlueDef g;
  g.a = 8;
  g.b = 0;
  g.normal = Vec3::UnitX();
  g.d_min = 0.95;
  g.d_max = 0.97;
  d.glue.push_back(g);
  Model model = build_model(d);
  State st = initial_state(model);
  Stepper stepper(model);
  int active = 0;
  for (int k = 0; k < 30; ++k) {
    const StepReport r = stepper.step(model, st);
    REQUIRE(r.limiting.status == SolveStatus::Optimal);
    const double sep = st.x(8, 0) - st.x(0, 0);
    CHECK(sep >= 0.95 - 1e-6);  // the solver's tolerance is 1e-8 relative
    CHECK(sep <= 0.97 + 1e-6);
    active += sep > 0.97 - 1e-4 ? 1 : 0;
  }
  CHECK(active > 0);  // the upper bound was reached: the glue did work
  // glue on a mesh whose material enforces no limits is a definition error
  d.materials[0].strain_limits.reset();
  CHECK_THROWS_AS(build_model(d), DefinitionError);
}

TEST_CASE("projection: triangles folded over within one step are turned back", "[projection]") {
  // The sheet's upper half is folded flat onto the lower half and stretched by 3% (inside the
  // limits): its triangles' normals point along -z, against the start normal +z, so they count as
  // flipped (DESIGN.md section 2), and the projection must turn every one of them back.
  Model model = sheet_model(8, 8, 0.95, 1.05);
  Points cand = model.X;
  const double mid = model.X.col(1).mean();
  for (int i = 0; i < cand.rows(); ++i)
    if (model.X(i, 1) > mid) {
      cand(i, 1) = mid - 1.03 * (model.X(i, 1) - mid);
      cand(i, 0) *= 1.03;
    }
  ProjectionProblem p = strain_problem(model, 0, model.X, cand, 0.01);
  REQUIRE(check_problem(p, p.target).flipped > 0);
  SolverSettings s;
  auto ipm = make_ipm_solver(s);
  Points x;
  const SolveReport r = project(p, *ipm, s, x);
  REQUIRE(r.status == SolveStatus::Optimal);
  const ProblemCheck c = check_problem(p, x);
  CHECK(c.flipped == 0);
  CHECK(c.max_violation < 1e-6);  // the solver's tolerance is 1e-8 on the residuals
}

TEST_CASE("projection: a step that starts turned over is set right against the last valid one", "[projection][step]") {
  // What a collision projection without strain constraints can leave: a vertex carried past its
  // neighbours, its triangles turned over and far outside the limits. With that start as the
  // reference (its normals, its frames as the fallback) the strain projection admits nothing
  // (ipm infeasible); with the last step that met the limits, it is solved, and the triangles
  // come back to the side they had there.
  const SimDef d = hanging_cloth_def(0.95, 1.05, 5.0);
  Model model = build_model(d);
  State st = initial_state(model);
  Stepper stepper(model);
  for (int k = 0; k < 5; ++k) REQUIRE(stepper.step(model, st).strain.flipped == 0);
  const Points valid = st.x;
  const int v = 4 * 9 + 4;  // the centre of the 9 x 9 grid
  const Vec3 across = st.x.row(v + 1) - st.x.row(v);
  st.x.row(v) += 1.6 * across.transpose();
  const StepReport r = stepper.step(model, st);
  REQUIRE(r.limiting.status == SolveStatus::Optimal);
  CHECK(*r.strain.max_violation < 1e-6);
  const Points n0 = triangle_normals(model, valid), n1 = triangle_normals(model, st.x);
  int turned = 0;
  for (int t = 0; t < n0.rows(); ++t) turned += n0.row(t).dot(n1.row(t)) <= 0 ? 1 : 0;
  CHECK(turned == 0);
}
