// Anisotropic limits (issue 22): warp and weft stretch and their shear, as directional LMIs and
// frame rows of the one projection, solved by ipm and SDPA alike.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "engine/measure/strain.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/solvers/ipm.hpp"
#include "engine/solvers/sdpa.hpp"

using namespace taut;

namespace {

// A 1 x 1 m sheet of n x n cells in the XY plane, woven with `a` (or isotropic at `iso` when a is
// absent); `pins`: vertex indices held.
Model woven_sheet(int n, std::optional<AnisotropicLimits> a, std::array<double, 2> iso, std::vector<int> pins) {
  SimDef d;
  MaterialDef m;
  m.name = "cloth";
  m.anisotropic = a;
  m.strain_limits = iso;
  d.materials.push_back(m);
  MeshDef md;
  md.name = "sheet";
  md.grid.resolution = {n, n};
  md.grid.plane = Plane::XY;
  d.meshes.push_back(md);
  if (!pins.empty()) {
    PinDef pin;
    pin.name = "pins";
    pin.vertices = std::move(pins);
    d.pins.push_back(pin);
  }
  return build_model(d);
}

AnisotropicLimits limits(std::array<double, 2> warp, std::array<double, 2> weft, double shear, Vec3 dir) {
  AnisotropicLimits a;
  a.warp = warp;
  a.weft = weft;
  a.shear = shear;
  a.warp_direction = dir;
  return a;
}

// The largest violation of any triangle's limits at x, measured as the step's verdict does.
double worst(const Model& model, const Points& x) {
  std::vector<ElementStrain> tris, tets;
  StrainStats stats;
  measure_strain(model, x, triangle_normals(model, model.X), tris, tets, stats);
  double w = 0;
  for (size_t e = 0; e < tris.size(); ++e) w = std::max(w, limit_violation(model.materials[0], tris[e]));
  return w;
}

// A sheet's positions under the in-plane linear map A (about the origin), then moved by noise.
Points mapped(const Model& model, const Mat2& A, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Points x = model.X;
  for (int i = 0; i < x.rows(); ++i) {
    const Vec2 p = A * Vec2(model.X(i, 0), model.X(i, 1));
    x.row(i) << p.x() + noise * u(rng), p.y() + noise * u(rng), noise * u(rng);
  }
  return x;
}

}  // namespace

TEST_CASE("anisotropic limits: the threads' stretch and shear are measured from F", "[projection]") {
  // F of threads at their rest length, sheared by g: a^T S b = sin(g / 2) exactly.
  const double g = 0.5;
  Mat32 F = Mat32::Zero();
  F.topRows<2>() << std::cos(g / 2), std::sin(g / 2), std::sin(g / 2), std::cos(g / 2);
  ElementStrain s{};
  measure_threads(F, Vec2(1, 0), s);
  CHECK(s.warp == Approx(1.0).epsilon(1e-14));
  CHECK(s.weft == Approx(1.0).epsilon(1e-14));
  CHECK(s.shear == Approx(std::sin(g / 2)).epsilon(1e-12));
  // a rotation of the whole element changes none of them; a warp along the other axis flips the
  // shear's sign convention only through b = a rotated by +90 degrees
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  ElementStrain r{};
  measure_threads(R * F, Vec2(1, 0), r);
  CHECK(r.shear == Approx(s.shear).epsilon(1e-12));
  // stretched threads: warp 1.1 along x, weft 0.9 along y, unsheared
  F.topRows<2>() << 1.1, 0, 0, 0.9;
  measure_threads(F, Vec2(1, 0), s);
  CHECK(s.warp == Approx(1.1));
  CHECK(s.weft == Approx(0.9));
  CHECK(std::abs(s.shear) < 1e-14);
  // the same F seen with the warp at 90 degrees: the threads swap
  measure_threads(F, Vec2(0, 1), s);
  CHECK(s.warp == Approx(0.9));
  CHECK(s.weft == Approx(1.1));
}

TEST_CASE("anisotropic limits: ipm and sdpa agree, and every round's answer keeps the threads within limits",
          "[projection][sdpa]") {
  // A 6 x 6 sheet with its warp at 30 degrees, targets mapped by a random stretch and shear well
  // outside the limits, corner 0 pinned. With one frame round both solvers solve the same convex
  // problem: objectives to 1e-6 relative and positions to 1e-5, as for the isotropic problems
  // (both stop at about 1e-8 relative gap). With the rounds (the default settings) the answer meets
  // every limit to 1e-7 as the verdict measures it, shear included.
  const AnisotropicLimits a = limits({0.97, 1.03}, {0.98, 1.02}, 0.15, Vec3(std::cos(0.52), std::sin(0.52), 0));
  const Model model = woven_sheet(6, a, anisotropic_envelope(a), {0});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 3; ++trial) {
    Mat2 A;
    A << 1 + 0.1 * u(rng), 0.35 * u(rng), 0.35 * u(rng), 1 + 0.1 * u(rng);
    const Points target = mapped(model, A, 0.01, 10 + trial);
    REQUIRE(worst(model, target) > 0.05);
    SolverSettings one;
    one.tolerance = 1e-9;
    one.max_rounds = 1;
    ProjectionProblem pi = strain_problem(model, 0, model.X, target, 0.05), ps = pi;
    auto ipm = make_ipm_solver(one);
    auto sdpa = make_sdpa_solver(one);
    Points xi, xs;
    const SolveReport ri = project(pi, *ipm, one, xi);
    const SolveReport rs = project(ps, *sdpa, one, xs);
    INFO("trial " << trial << ": ipm " << to_string(ri.status) << " " << ri.message << "; sdpa " << to_string(rs.status)
                  << " " << rs.message);
    REQUIRE(ri.status == SolveStatus::Optimal);
    REQUIRE(rs.status == SolveStatus::Optimal);
    CHECK(std::abs(ri.objective - rs.objective) <= 1e-6 * rs.objective);
    CHECK((xi - xs).cwiseAbs().maxCoeff() < 1e-5);
    // one round already bounds the threads' stretch (exact above, conservative below)
    std::vector<ElementStrain> tris, tets;
    StrainStats stats;
    measure_strain(model, xi.topRows(model.num_vertices()), triangle_normals(model, model.X), tris, tets, stats);
    for (const ElementStrain& e : tris) {
      CHECK(e.warp <= a.warp[1] + 1e-7);
      CHECK(e.warp >= a.warp[0] - 1e-7);
      CHECK(e.weft <= a.weft[1] + 1e-7);
      CHECK(e.weft >= a.weft[0] - 1e-7);
      CHECK_FALSE(e.flipped);
    }
    // the rounds: the shear too, in the answer's own frame
    SolverSettings rounds;
    rounds.tolerance = 1e-9;
    ProjectionProblem pr = strain_problem(model, 0, model.X, target, 0.05);
    Points xr;
    const SolveReport rr = project(pr, *ipm, rounds, xr);
    REQUIRE(rr.status == SolveStatus::Optimal);
    INFO("rounds " << rr.rounds << " " << rr.message);
    CHECK(worst(model, xr.topRows(model.num_vertices())) < 1e-7);
    CHECK(check_problem(pr, xr).max_row_violation < 1e-7);
  }
}

TEST_CASE("anisotropic limits let a woven sheet shear where isotropic limits cannot", "[projection]") {
  // All four edges of a 4 x 4 sheet held where a shear of 2 x 0.4 rad (threads at their rest
  // length, a^T S b = sin 0.4 = 0.39) puts them. Isotropic limits [0.98, 1.02] cannot hold
  // (sigma = cos 0.4 +- sin 0.4 = 1.31 and 0.53 on the affine map, which the held edges force);
  // threads at [0.98, 1.02] with shear up to 0.45 are met by the target itself, untouched; with
  // shear up to 0.3 they are not, and the projection says so.
  const int n = 4;
  std::vector<int> edge;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      if (i == 0 || j == 0 || i == n || j == n) edge.push_back(j * (n + 1) + i);
  const double h = 0.4;
  Mat2 A;
  A << std::cos(h), std::sin(h), std::sin(h), std::cos(h);
  SolverSettings s;
  s.tolerance = 1e-9;
  auto ipm = make_ipm_solver(s);
  {
    const Model iso = woven_sheet(n, std::nullopt, {0.98, 1.02}, edge);
    ProjectionProblem p = strain_problem(iso, 0, iso.X, mapped(iso, A, 0, 1), 0.05);
    Points x;
    CHECK(project(p, *ipm, s, x).status == SolveStatus::Infeasible);
  }
  {
    const AnisotropicLimits a = limits({0.98, 1.02}, {0.98, 1.02}, 0.45, Vec3::UnitX());
    const Model woven = woven_sheet(n, a, anisotropic_envelope(a), edge);
    const Points target = mapped(woven, A, 0, 1);
    ProjectionProblem p = strain_problem(woven, 0, woven.X, target, 0.05);
    Points x;
    const SolveReport r = project(p, *ipm, s, x);
    CHECK(r.status == SolveStatus::Optimal);
    CHECK((x.topRows(woven.num_vertices()) - target).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(worst(woven, target) == 0.0);
  }
  {
    const AnisotropicLimits a = limits({0.98, 1.02}, {0.98, 1.02}, 0.3, Vec3::UnitX());
    const Model woven = woven_sheet(n, a, anisotropic_envelope(a), edge);
    ProjectionProblem p = strain_problem(woven, 0, woven.X, mapped(woven, A, 0, 1), 0.05);
    Points x;
    CHECK(project(p, *ipm, s, x).status == SolveStatus::Infeasible);
  }
}
