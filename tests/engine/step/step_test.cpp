// The step: its stages, and strain limiting inside it (limits at every step, glue, triangles
// turned over and set right).
#include <catch2/catch.hpp>

#include "bench/fixtures.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/solvers/ipm.hpp"
#include "engine/step/state_io.hpp"
#include "engine/step/step.hpp"

using namespace taut;

namespace {

// A soft 8x8 cloth (stretch 50 N/m: gravity alone would stretch it beyond 5%) hanging by its two
// corners at z = +0.5 (vertices 72 and 80), with strain limits [lo, hi].
SimDef hanging_cloth_def(double lo, double hi, double shear) {
  SheetSpec spec;
  spec.plane = Plane::XZ;
  spec.center = Vec3(0, 1, 0);
  spec.limits = std::array<double, 2>{lo, hi};
  SimDef d = sheet_def(spec);
  MaterialDef& m = d.materials[0];
  m.cloth.stretch = 50.0;
  m.cloth.shear = shear;
  m.damping.mass = 0.1;
  d.pins.push_back(far_corners_pin(spec));
  d.dt = 0.01;
  return d;
}

}  // namespace

TEST_CASE("stages: the step is integrate, finish, measure", "[step]") {
  SheetSpec spec;
  spec.cells = {4, 4};
  SimDef def = sheet_def(spec);
  def.dt = 0.01;
  const Model model = build_model(def);
  Stepper stepper(model);
  CHECK(stepper.stage_names() == std::vector<std::string>{"integrate", "finish", "measure"});
  State s = initial_state(model);
  const StepReport r = stepper.step(model, s);
  REQUIRE(r.wall.size() == 3);
  CHECK(r.wall[0].name == "integrate");
  CHECK(r.total >= r.wall[0].seconds);
  CHECK(s.step == 1);
  CHECK(s.t == Approx(0.01));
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
  Model model = limited_sheet(8, 8, 0.95, 1.05);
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

TEST_CASE("step: a State saved mid-run and restored into a new stepper continues the run bit for bit", "[step]") {
  // Everything a step reads from earlier steps is in State (the last configuration within the
  // limits, scripted poses, auto mode's counts and the duals and correction a global projection
  // starts from): a
  // fresh Stepper given a copy continues exactly as the uninterrupted run. At [0.99, 1.01] the
  // soft cloth breaks its limits in integration in the steps compared, and in global mode each
  // projection is warm-started from the last step's duals.
  SimDef def = hanging_cloth_def(0.99, 1.01, 5.0);
  def.materials[0].limiting.mode = StrainMode::Global;
  const Model model = build_model(def);
  State s = initial_state(model);
  State through;  // the uninterrupted run's state after 10 steps
  bool warm = false;
  {
    Stepper stepper(model);
    for (int k = 0; k < 5; ++k) stepper.step(model, s);
    through = s;
    for (int k = 0; k < 5; ++k) {
      const StepReport r = stepper.step(model, through);
      warm = warm || (r.limiting.mode_used == "global" && !through.strain_memory.at(0).duals.empty() &&
                      through.strain_memory.at(0).correction.rows() > 0);
    }
  }
  CHECK(warm);  // the warm start was exercised
  REQUIRE(s.last_valid.x.rows() == s.x.rows());
  const State saved = s;
  auto run_on = [&](State st) {
    Stepper stepper(model);
    for (int k = 0; k < 5; ++k) REQUIRE(stepper.step(model, st).limiting.status == SolveStatus::Optimal);
    return st;
  };
  // b: through bytes (state_io, the checkpoints' format), which must keep every bit
  const State a = run_on(saved), b = run_on(load_state(save_state(saved), model));
  CHECK(a.step == 10);
  CHECK((a.x - through.x).cwiseAbs().maxCoeff() == 0.0);
  CHECK((a.v - through.v).cwiseAbs().maxCoeff() == 0.0);
  CHECK((a.x - b.x).cwiseAbs().maxCoeff() == 0.0);
  CHECK((a.v - b.v).cwiseAbs().maxCoeff() == 0.0);
  CHECK(a.last_valid.step == b.last_valid.step);
}

TEST_CASE("strain stage: a global projection starts from the last step's correction and needs fewer iterations",
          "[step]") {
  // The correction (answer less targets) of a hanging sheet changes little from step to step, so
  // the targets plus the last one are nearly this step's answer: the first round takes its frames
  // and its start from there. The same run with the correction dropped before every step (the
  // targets' frames and start, the last step's duals as before) must reach the same limits with
  // more iterations; both are deterministic counts.
  SimDef def = hanging_cloth_def(0.999, 1.001, 5.0);
  def.materials[0].limiting.mode = StrainMode::Global;
  const Model model = build_model(def);
  auto run = [&](bool keep) {
    State s = initial_state(model);
    Stepper stepper(model);
    int iterations = 0, rounds = 0, guessed = 0;
    for (int k = 0; k < 20; ++k) {
      if (!keep && !s.strain_memory.empty()) s.strain_memory.at(0).correction = Points{};
      guessed += !s.strain_memory.empty() && s.strain_memory.at(0).correction.rows() > 0 ? 1 : 0;
      const StepReport r = stepper.step(model, s);
      REQUIRE(r.limiting.status == SolveStatus::Optimal);
      REQUIRE(r.strain.flipped == 0);
      REQUIRE(*r.strain.max_violation < 1e-6);  // (the solver's tolerance is 1e-8 on the residuals)
      iterations += r.limiting.iterations;
      rounds += r.limiting.rounds;
    }
    return std::array<int, 3>{iterations, rounds, guessed};
  };
  const auto with = run(true), without = run(false);
  INFO("iterations " << with[0] << " against " << without[0] << ", rounds " << with[1] << " against " << without[1]);
  CHECK(with[2] > 10);  // the guess was used in most steps
  CHECK(without[2] == 0);
  CHECK(with[0] < without[0]);
  CHECK(with[1] <= without[1]);
}

TEST_CASE("step: a State's bytes are refused when truncated, altered in length or of another model", "[step]") {
  const Model model = build_model(hanging_cloth_def(0.99, 1.01, 5.0));
  State s = initial_state(model);
  Stepper stepper(model);
  stepper.step(model, s);
  const std::string bytes = save_state(s);
  CHECK(load_state(bytes, model).x == s.x);
  CHECK_THROWS_AS(load_state(bytes.substr(0, bytes.size() - 1), model), StateFormatError);
  CHECK_THROWS_AS(load_state(bytes + "x", model), StateFormatError);
  CHECK_THROWS_AS(load_state("TAUTST00" + bytes.substr(8), model), StateFormatError);  // another version
  std::string huge = bytes;
  for (int i = 8; i < 16; ++i) huge[size_t(i)] = char(0xff);  // x's row count
  CHECK_THROWS_AS(load_state(huge, model), StateFormatError);
  SheetSpec other;
  other.cells = {4, 4};
  CHECK_THROWS_AS(load_state(bytes, sheet_model(other)), StateFormatError);
}

TEST_CASE("step: the strain stage reports the energy its projection adds: the integrator alone never adds any",
          "[step][projection]") {
  // A 12 x 12 sheet of 50 N/m hanging by two corners, released from rest with no damping: gravity
  // stretches it past 5% within a few steps. Backward Euler on this convex-enough potential only
  // loses energy, so with the limits out of reach the energy never rises above its start. With
  // [0.95, 1.05] and the paper's mass metric (Eq. 1) the projections add elastic energy and the
  // sheet gains some (every joule of it one the projections reported); in the incremental
  // potential's metric (M + dt^2 K, the default) the same sheet never rises above its start. The
  // 1e-9 J margin is Newton's tolerance on these steps.
  auto run = [](double lo, double hi, bool incremental) {
    SheetSpec spec;
    spec.cells = {12, 12};
    spec.limits = std::array<double, 2>{lo, hi};
    SimDef d = sheet_def(spec);
    d.materials[0].cloth.stretch = 50.0;
    d.materials[0].cloth.shear = 5.0;
    d.materials[0].limiting.mode = StrainMode::Global;
    d.materials[0].limiting.incremental_metric = incremental;
    d.pins.push_back(far_corners_pin(spec));
    d.dt = 0.01;
    const Model model = build_model(d);
    State st = initial_state(model);
    Stepper stepper(model);
    const double e0 = mechanical_energy(model, st);
    struct Out {
      double rise = 0, added = 0, max_violation = 0;
      int projected = 0, idle_nonzero = 0;
      std::string metric;
    } out;
    for (int k = 0; k < 12; ++k) {
      const StepReport r = stepper.step(model, st);
      REQUIRE(r.limiting.active);
      REQUIRE(r.limiting.status == SolveStatus::Optimal);
      out.metric = r.limiting.metric;
      out.rise = std::max(out.rise, r.energy - e0);
      out.added += std::max(0.0, r.limiting.energy_change);
      out.max_violation = std::max(out.max_violation, r.verdict.max_violation);
      if (r.limiting.iterations > 0)
        ++out.projected;
      else if (r.limiting.energy_change != 0.0)
        ++out.idle_nonzero;  // a projection that moved nothing changes nothing
    }
    return out;
  };
  const auto wide = run(0.01, 100.0, true);
  CHECK(wide.projected == 0);
  CHECK(wide.idle_nonzero == 0);
  CHECK(wide.rise <= 1e-9);
  const auto mass = run(0.95, 1.05, false);
  CHECK(mass.metric == "mass");
  CHECK(mass.projected > 0);
  CHECK(mass.idle_nonzero == 0);
  CHECK(mass.rise > 0);                   // this sheet gains energy (measured 6.3e-4 J) ...
  CHECK(mass.rise <= mass.added + 1e-9);  // ... and no more than its projections added
  const auto inc = run(0.95, 1.05, true);
  INFO("energy added by the projections: mass metric " << mass.added << " J, incremental " << inc.added << " J");
  CHECK(inc.metric == "incremental");
  CHECK(inc.projected > 0);
  CHECK(inc.max_violation <= 1e-6);  // the limits still hold, to the verdict's tolerance
  CHECK(inc.rise <= 1e-9);
  CHECK(inc.added < 0.5 * mass.added);
}

TEST_CASE("build_model: a thickness above the mesh's edges is a note, not a change", "[step]") {
  // A 1 cm sheet of 32 x 32 cells (edges of 0.31 mm) at the default thickness of 1 mm: the model
  // keeps the thickness (it is the cloth's own) and says what it means; a 1 m sheet says nothing,
  // and neither does the small sheet once the scene sets a thickness below its edges.
  SheetSpec spec;
  spec.cells = {32, 32};
  spec.size = Vec2(0.01, 0.01);
  SimDef d = sheet_def(spec);
  d.collisions = CollisionDef{};
  const Model small = build_model(d);
  CHECK(small.collisions->thickness == CollisionDef{}.thickness);
  REQUIRE(small.notes.size() == 1);
  CHECK_THAT(small.notes[0], Catch::Matchers::StartsWith("collisions.thickness 0.001 m is more than the shortest "
                                                         "edge of mesh 'sheet' (0.000312 m)"));
  d.collisions->thickness = 1e-4;
  CHECK(build_model(d).notes.empty());
  spec.size = Vec2(1.0, 1.0);
  SimDef big = sheet_def(spec);
  big.collisions = CollisionDef{};
  CHECK(build_model(big).notes.empty());
}
