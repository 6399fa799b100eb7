// Backward Euler: settling, energy behaviour and stiff stability.
#include <catch2/catch.hpp>

#include <functional>

#include <omp.h>

#include "bench/fixtures.hpp"
#include "engine/dynamics/backward_euler.hpp"
#include "engine/step/step.hpp"

using namespace taut;

namespace {

// An n x n unit sheet hanging by the two corners of its far edge (z = +0.5).
SimDef pinned_sheet(int n, double dt, double mass_damping) {
  SheetSpec spec;
  spec.cells = {n, n};
  spec.plane = Plane::XZ;
  spec.center = Vec3(0, 1, 0);
  SimDef def = sheet_def(spec);
  def.dt = dt;
  def.materials[0].damping.mass = mass_damping;
  def.pins.push_back(far_corners_pin(spec));
  return def;
}

// A 1 x 0.2 x 0.2 m box of 10 x 2 x 2 cells of tetrahedra, the default solid material.
SimDef rubber_bar(double mass_damping, const Vec3& center) {
  SimDef def;
  MaterialDef m;
  m.name = "rubber";
  m.kind = MaterialKind::Solid;
  m.damping.mass = mass_damping;
  def.materials.push_back(m);
  MeshDef mesh;
  mesh.name = "bar";
  mesh.source = MeshSource::Box;
  mesh.box.size = {1.0, 0.2, 0.2};
  mesh.box.resolution = {10, 2, 2};
  mesh.box.center = center;
  def.meshes.push_back(mesh);
  return def;
}

double kinetic(const Model& m, const State& s) {
  double k = 0;
  for (int i = 0; i < m.num_vertices(); ++i) k += 0.5 * m.mass[i] * s.v.row(i).squaredNorm();
  return k;
}

// kinetic + gravitational + elastic energy
double total_energy(const Model& m, const State& s) {
  double e = kinetic(m, s);
  for (int i = 0; i < m.num_vertices(); ++i) e -= m.mass[i] * m.gravity.dot(s.x.row(i).transpose());
  for (const auto& t : m.tris) {
    const Vec3 q[3] = {s.x.row(t.v[0]), s.x.row(t.v[1]), s.x.row(t.v[2])};
    e += membrane_energy(q, t.rest, m.membrane[t.material], nullptr, nullptr);
  }
  for (const auto& h : m.hinges) {
    const Vec3 q[4] = {s.x.row(h.v[0]), s.x.row(h.v[1]), s.x.row(h.v[2]), s.x.row(h.v[3])};
    e += hinge_energy(h, q, nullptr, nullptr);
  }
  return e;
}

}  // namespace

TEST_CASE("a free vertex set falls as gravity says: pinned vertices stay put", "[step]") {
  SimDef def = pinned_sheet(4, 0.01, 0);
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  stepper.step(model, s);
  // one backward Euler step from rest: the sheet barely deforms, so v ~ g h everywhere but near the pins
  const int far = 0;  // the corner opposite the pinned edge
  CHECK(s.v(far, 1) == Approx(-9.81 * 0.01).epsilon(0.05));
  for (int v : model.pins[0].vertices) CHECK((s.x.row(v) - model.X.row(v)).norm() == 0.0);
}

TEST_CASE("a damped pinned cloth settles", "[step]") {
  const Model model = build_model(pinned_sheet(8, 0.02, 2.0));
  Stepper stepper(model);
  State s = initial_state(model);
  for (int i = 0; i < 400; ++i) stepper.step(model, s);
  // at rest the kinetic energy is a vanishing fraction of the potential energy released (~ m g L = 1 J)
  INFO("kinetic energy " << kinetic(model, s));
  CHECK(kinetic(model, s) < 1e-6);
  // hanging below the pins
  CHECK(s.x.col(1).minCoeff() < 0.2);
}

TEST_CASE("undamped swing: backward Euler never gains energy", "[step]") {
  SimDef def = pinned_sheet(8, 0.01, 0.0);
  def.newton.tolerance = 1e-6;  // tight, so that the energy balance is the integrator's, not Newton's
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  const double e0 = total_energy(model, s);
  double previous = e0;
  for (int i = 0; i < 150; ++i) {
    stepper.step(model, s);
    const double e = total_energy(model, s);
    // backward Euler dissipates: each step's energy is at most the previous one's. The margin
    // 1e-9 J is roundoff plus the Newton tolerance (1e-6 m/s on ~0.1 kg), not a physical allowance.
    CHECK(e <= previous + 1e-9);
    previous = e;
  }
  CHECK(previous < e0);
}

TEST_CASE("stretch 1e6 times the default with a large step stays finite", "[step][stiff]") {
  SimDef def = pinned_sheet(12, 1.0 / 30.0, 0.0);
  def.materials[0].cloth.stretch *= 1e6;
  def.materials[0].cloth.shear *= 1e6;
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  StepReport r;
  for (int i = 0; i < 30; ++i) {
    r = stepper.step(model, s);
    REQUIRE(s.x.allFinite());
    REQUIRE(s.v.allFinite());
  }
  // stiff cloth hardly stretches, however large the step
  CHECK(r.strain.max_sigma < 1.01);
  CHECK(r.strain.max_sigma > 0.0);
}

TEST_CASE("a tetrahedral bar pinned at one end sags and settles", "[step]") {
  SimDef def = rubber_bar(5.0, Vec3(0.5, 0, 0));
  const TetMesh box = make_box(def.meshes[0].box);
  PinDef pin;
  pin.name = "clamp";
  for (int v = 0; v < box.x.rows(); ++v)
    if (box.x(v, 0) < 1e-9) pin.vertices.push_back(v);
  def.pins.push_back(pin);
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  StepReport r;
  for (int i = 0; i < 200; ++i) r = stepper.step(model, s);
  const double tip = s.x.col(1).minCoeff();
  CHECK(tip < -0.05);  // sags
  CHECK(tip > -1.0);   // but is held: not a free fall (which would be 20 m after 2 s)
  // settled: what moves is a small fraction of the potential energy given up
  double released = 0;
  for (int i = 0; i < model.num_vertices(); ++i) released += model.mass[i] * 9.81 * (model.X(i, 1) - s.x(i, 1));
  INFO("kinetic " << kinetic(model, s) << " J of " << released << " J released");
  CHECK(kinetic(model, s) < 1e-3 * released);
  CHECK(r.strain.flipped == 0);
}

TEST_CASE("scripted pins move the cloth", "[step]") {
  const Model model = build_model(pinned_sheet(4, 0.01, 0));
  Stepper stepper(model);
  State s = initial_state(model);
  PinTransform tf;
  tf.translate = {0.05, 0, 0};
  set_pin_transform(model, s, 0, tf);
  stepper.step(model, s);
  for (int v : model.pins[0].vertices) {
    CHECK(s.x(v, 0) == Approx(model.X(v, 0) + 0.05));
    CHECK(s.v(v, 0) == Approx(5.0));
  }
}

TEST_CASE("backward Euler gives the same bits with one thread and with three", "[step]") {
  // 20,402 triangles: the per-element loops run in parallel (above 20,000). The elastic energy
  // that the line search compares is summed in element order, whatever the threads' shares.
  const Model model = build_model(pinned_sheet(101, 0.01, 0));
  REQUIRE(model.tris.size() > 20000);
  State s = initial_state(model);
  s.x.col(0) *= 1.2;  // stretched, so that the elastic energy dominates the objective
  const int before = omp_get_max_threads();
  auto solve_with = [&](int threads) {
    omp_set_num_threads(threads);
    BackwardEuler be(model);
    Points x = s.x;
    const NewtonReport r = be.solve(model, s.x, s.v, s.x, x);
    REQUIRE(r.failure.empty());
    return std::make_pair(x, r.objective);
  };
  const auto [x1, f1] = solve_with(1);
  const auto [x3, f3] = solve_with(3);
  omp_set_num_threads(before);
  CHECK(f1 == f3);
  CHECK((x1 - x3).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("newton.max_iterations = 1 is one linearised solve: marked so, not capped, and it never gains energy",
          "[step]") {
  // An undamped 8 x 8 sheet swinging from two corners: each step's single Newton iteration with
  // its line search still lowers the incremental potential, so the energy never rises above its
  // start (1e-9 J: rounding of the energy sums). With the default cap, the same steps converge.
  SimDef def = pinned_sheet(8, 0.02, 0.0);
  def.newton.max_iterations = 1;
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  const double e0 = total_energy(model, s);
  int linearised = 0;
  for (int i = 0; i < 30; ++i) {
    const StepReport r = stepper.step(model, s);
    CHECK(r.newton.iterations == 1);
    CHECK_FALSE(r.newton.capped);
    CHECK(r.newton.failure.empty());
    linearised += r.newton.linearised ? 1 : 0;
    CHECK(total_energy(model, s) <= e0 + 1e-9);
  }
  CHECK(linearised > 20);  // a step that converges in one iteration is converged, not linearised
  const Model full = build_model(pinned_sheet(8, 0.02, 0.0));
  Stepper fs(full);
  State t = initial_state(full);
  for (int i = 0; i < 5; ++i) {
    const StepReport r = fs.step(full, t);
    CHECK_FALSE(r.newton.linearised);
  }
}

namespace {

// 40 steps of a 16 x 16 sheet at limits [0.95, 1.05] falling from two corners, with `set` applied
// to its definition: every step converges and never ends above the start's energy (1e-9 J:
// rounding of the sums). Returns the end positions; `totals` sums the Newton reports.
Points run_limited_sheet(const std::function<void(SimDef&)>& set, NewtonReport& totals) {
  SimDef def = pinned_sheet(16, 0.01, 0.0);
  def.materials[0].strain_limits = std::array<double, 2>{0.95, 1.05};
  set(def);
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  const double e0 = total_energy(model, s);
  totals = {};
  for (int i = 0; i < 40; ++i) {
    const StepReport r = stepper.step(model, s);
    REQUIRE(r.newton.failure.empty());
    CHECK(r.newton.converged);
    CHECK(r.newton.factorisations >= 1);
    totals.iterations += r.newton.iterations;
    totals.factorisations += r.newton.factorisations;
    totals.projected_factorisations += r.newton.projected_factorisations;
    CHECK(total_energy(model, s) <= e0 + 1e-9);
  }
  return s.x;
}

}  // namespace

TEST_CASE("newton.exact_hessian: fewer iterations on a hanging sheet, the same steps, never more energy", "[step]") {
  // Once the sheet swings in, the strain stage leaves compressed elements, where the exact Hessian
  // differs from the projected one. With the exact Hessian wherever it is positive definite,
  // Newton converges quadratically and needs fewer iterations (measured 136 against 245); both
  // runs solve the same minimisations, so they stay within a few Newton tolerances (1e-3 m/s * dt
  // per step) of each other. Every iteration factorises (reuse_factor off, the default).
  NewtonReport exact, projected;
  const Points xe = run_limited_sheet([](SimDef& d) { d.newton.exact_hessian = true; }, exact);
  const Points xp = run_limited_sheet([](SimDef& d) { d.newton.exact_hessian = false; }, projected);
  CHECK(projected.projected_factorisations == projected.iterations);  // off: every factorisation projected
  CHECK(exact.projected_factorisations < exact.iterations);           // on: the exact Hessian was used
  CHECK(exact.iterations < 0.8 * projected.iterations);               // and it saves iterations
  CHECK((xe - xp).cwiseAbs().maxCoeff() < 1e-3);                      // m, after 40 steps of 1e-5 m tolerance each
}

TEST_CASE("newton.reuse_factor: fewer factorisations, the same steps to the tolerance, never more energy", "[step]") {
  // Chord iterations reuse the last factor while they halve the update, and count the update
  // still to go (ratio / (1 - ratio) of it) against the tolerance, so both runs meet the same
  // Newton tolerance: after 40 steps of 1e-5 m (1e-3 m/s * dt) each they stay within 1e-3 m of
  // each other. Measured: 65 factorisations against 136.
  NewtonReport reuse, full;
  const Points xr = run_limited_sheet([](SimDef& d) { d.newton.reuse_factor = true; }, reuse);
  const Points xf = run_limited_sheet([](SimDef& d) { d.newton.reuse_factor = false; }, full);
  CHECK(full.factorisations == full.iterations);  // off: a factorisation per iteration
  CHECK(reuse.factorisations < 0.8 * full.factorisations);
  CHECK((xr - xf).cwiseAbs().maxCoeff() < 1e-3);
}

TEST_CASE("newton.exact_hessian on tetrahedra: the deferred projection serves the iterations that need it", "[step]") {
  // A bar squashed to a quarter of its length and released: the compressed neo-Hookean elements
  // make the exact Hessian indefinite in the first iterations, so those fall back to the
  // projected one (formed only then); the run with the projection always on solves the same
  // minimisations, so the two end within a few Newton tolerances (1e-3 m/s * dt per step). The
  // system is small enough for CHOLMOD's simplicial factorisation, which as LDL^T once accepted
  // the indefinite Hessian: Newton then found no decrease and called the unmoved bar converged.
  auto run = [](bool exact, NewtonReport& totals) {
    SimDef def = rubber_bar(1.0, Vec3::Zero());
    // the projection must leave the damping term out, then add it back
    def.materials[0].damping.stiffness = 0.01;
    def.newton.exact_hessian = exact;
    def.dt = 0.02;
    def.gravity = Vec3::Zero();
    const Model model = build_model(def);
    Stepper stepper(model);
    State s = initial_state(model);
    s.x.col(0) *= 0.25;
    totals = {};
    for (int i = 0; i < 10; ++i) {
      const StepReport r = stepper.step(model, s);
      REQUIRE(r.newton.failure.empty());
      CHECK(r.newton.line_search_cuts < 40);  // each step found a decrease
      totals.iterations += r.newton.iterations;
      totals.projected_factorisations += r.newton.projected_factorisations;
    }
    return s.x;
  };
  NewtonReport exact, projected;
  const Points xe = run(true, exact);
  const Points xp = run(false, projected);
  CHECK(exact.projected_factorisations > 0);  // the fallback ran
  CHECK(exact.projected_factorisations < exact.iterations);
  CHECK(projected.projected_factorisations == projected.iterations);
  CHECK((xe - xp).cwiseAbs().maxCoeff() < 1e-3);
}

TEST_CASE("newton.extrapolate: a sheet sliding off a buckling saddle needs fewer iterations", "[step]") {
  // A vertical sheet hanging from its top corners, strain limited: the projections leave it
  // compressed along its top, where it buckles in the first steps. The exact Hessian is indefinite
  // there, and along the projected one's direction the potential falls almost linearly, by about
  // the same small step per iteration (measured: step 8 capped at 50 iterations without, 38 with).
  // Longer steps along the same direction, kept while the potential falls, cut that. (The strain
  // stage's projections change the energy, so it is compared at the end, not per step.)
  auto run = [](bool extrapolate, NewtonReport& totals, int& capped) {
    SheetSpec spec;
    spec.cells = {32, 32};
    spec.plane = Plane::XY;
    spec.center = Vec3(0, 1, 0);
    spec.limits = std::array<double, 2>{0.95, 1.05};
    SimDef def = sheet_def(spec);
    def.materials[0].damping.mass = 0.05;
    def.pins.push_back(far_corners_pin(spec));
    def.newton.extrapolate = extrapolate;
    const Model model = build_model(def);
    Stepper stepper(model);
    State s = initial_state(model);
    totals = {};
    capped = 0;
    for (int i = 0; i < 12; ++i) {
      const StepReport r = stepper.step(model, s);
      REQUIRE(r.newton.failure.empty());
      totals.iterations += r.newton.iterations;
      totals.extrapolations += r.newton.extrapolations;
      capped += r.newton.capped;
    }
    return total_energy(model, s);
  };
  NewtonReport with, without;
  int capped_with = 0, capped_without = 0;
  const double e_with = run(true, with, capped_with);
  const double e_without = run(false, without, capped_without);
  CAPTURE(with.iterations, without.iterations, capped_with, capped_without, e_with, e_without);
  CHECK(without.extrapolations == 0);
  CHECK(with.extrapolations > 0);
  CHECK(with.iterations < 0.9 * without.iterations);
  CHECK(capped_with <= capped_without);
  // J, 1e-4 of the energy: the same motion, each step converged to the Newton tolerance
  CHECK(std::abs(e_with - e_without) < 1e-4 * std::abs(e_without));
}
