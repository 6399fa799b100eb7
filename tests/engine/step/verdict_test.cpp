// The step's verdict: each guarantee checked on the end state, where it breaks, what the step
// used, and strict runs that fail at the first broken guarantee.
#include <catch2/catch.hpp>

#include "bench/fixtures.hpp"
#include "engine/projection/strain_problem.hpp"
#include "engine/registry.hpp"
#include "engine/solvers/rescued.hpp"
#include "engine/step/step.hpp"
#include "engine/step/verdict.hpp"

using namespace taut;

namespace {

// A soft 8x8 sheet (5 N/m: gravity alone stretches it far past 1%) hanging by two corners.
SimDef soft_hanging_sheet(double lo, double hi, const std::string& solver) {
  SheetSpec spec;
  spec.plane = Plane::XZ;
  spec.center = Vec3(0, 1, 0);
  spec.limits = std::array<double, 2>{lo, hi};
  SimDef d = sheet_def(spec);
  d.materials[0].cloth.stretch = 5.0;
  d.materials[0].limiting.solver = solver;
  d.pins.push_back(far_corners_pin(spec));
  d.dt = 0.01;
  return d;
}

// A solver that always fails numerically, so that a rescue must answer.
class FailingSolver : public ProjectionSolver {
 public:
  std::string name() const override { return "failing"; }
  SolveReport solve(const ProjectionProblem& p, Points& x, bool) override {
    x = p.target;
    SolveReport r;
    r.status = SolveStatus::NumericalFailure;
    r.message = "scaling failed at iteration 3";
    r.iterations = 3;
    return r;
  }
};

}  // namespace

TEST_CASE("verdict: ipm holds every guarantee on a soft sheet at tight limits", "[step][verdict]") {
  const Model model = build_model(soft_hanging_sheet(0.99, 1.01, "ipm"));
  Stepper stepper(model);
  State s = initial_state(model);
  for (int k = 0; k < 20; ++k) {
    const StepReport r = stepper.step(model, s);
    INFO("step " << k << ": " << r.verdict.broken());
    CHECK(r.verdict.held());
    CHECK(r.verdict.max_violation <= kStrainHeld);
    CHECK(r.verdict.worst.empty());
    CHECK(r.verdict.used.empty());
  }
}

TEST_CASE("verdict: narain misses tight limits, and the verdict says by how much and where", "[step][verdict]") {
  // one pass per step (no substeps), so that the verdict is that of the end state
  SimDef def = soft_hanging_sheet(0.99, 1.01, "narain");
  def.substeps.enabled = false;
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  StepReport r;
  // it meets them while the sheet is still falling, and misses them once it hangs (step 7 here)
  for (int k = 0; k < 20 && r.verdict.held(); ++k) r = stepper.step(model, s);
  REQUIRE_FALSE(r.verdict.held());
  CHECK_FALSE(r.verdict.strain);
  CHECK(r.verdict.contacts);  // no collisions: nothing to leave
  CHECK(r.verdict.max_violation > kStrainHeld);
  REQUIRE_FALSE(r.verdict.worst.empty());
  const ElementBreach& w = r.verdict.worst.front();
  CHECK(w.mesh == "sheet");
  CHECK(w.triangle);
  CHECK(w.violation == r.verdict.max_violation);  // the worst comes first
  // the breach is the report's own measurement of that element
  const auto [lo, hi] = *model.materials[0].strain_limits;
  const ElementStrain& es = s.tri_strain[size_t(w.element)];
  CHECK(std::max(es.sigma_max - hi, lo - es.sigma_min) == w.violation);
  CHECK(r.verdict.broken().find("strain limits: max violation") == 0);
  CHECK(r.verdict.broken().find("mesh 'sheet' triangle " + std::to_string(w.element)) != std::string::npos);
  CHECK(r.verdict.stage() == "strain");
}

TEST_CASE("verdict: a strict model fails the step that breaks a guarantee, naming stage and element",
          "[step][verdict]") {
  SimDef def = soft_hanging_sheet(0.99, 1.01, "narain");
  def.strict = true;
  def.substeps.enabled = false;  // (split finer, down to dt / 64, narain holds these limits)
  const Model model = build_model(def);
  Stepper stepper(model);
  State s = initial_state(model);
  try {
    for (int k = 0; k < 20; ++k) stepper.step(model, s);
    FAIL("no step failed");
  } catch (const StepError& e) {
    CHECK(e.stage == "strain");
    CHECK(std::string(e.what()).find("mesh 'sheet' triangle") != std::string::npos);
    CHECK(std::string(e.what()).find("(strict)") != std::string::npos);
  }
}

TEST_CASE("verdict: an element turned over and contacts left are named: only enforced limits count",
          "[step][verdict]") {
  const Model model = limited_sheet(4, 4, 0.95, 1.05);
  State s = initial_state(model);
  StrainStats stats;
  measure_state(model, s, stats);
  StepReport r;
  REQUIRE(check_step(model, s, r).held());
  s.tri_strain[7].flipped = true;
  StepVerdict v = check_step(model, s, r);
  CHECK_FALSE(v.inversion);
  CHECK(v.strain);
  CHECK(v.flipped == 1);
  REQUIRE(v.worst.size() == 1);
  CHECK(v.worst[0].element == 7);
  CHECK(v.broken() == "inversion: 1 element(s) turned over (mesh 'sheet' triangle 7, sigma 1..1)");
  r.collisions.active = true;
  r.collisions.remaining = 2;
  r.collisions.message = "strain limits relaxed to no inversion from iteration 2";
  v = check_step(model, s, r);
  CHECK_FALSE(v.contacts);
  CHECK(v.stage() == "collide");
  REQUIRE(v.used.size() == 1);
  CHECK(v.used[0] == "collisions: strain limits relaxed to no inversion from iteration 2");
  // the same breaches on a material whose limits are only measured break no guarantee
  SheetSpec spec;
  spec.limits = std::array<double, 2>{0.95, 1.05};
  SimDef def = sheet_def(spec);
  def.materials[0].limiting.enabled = false;
  const Model measured = build_model(def);
  State m = initial_state(measured);
  measure_state(measured, m, stats);
  m.tri_strain[7] = {0.5, 2.0, true};
  CHECK(check_step(measured, m, StepReport{}).held());
}

TEST_CASE("rescue: a solve another solver answered is counted and named, never silent", "[solvers][verdict]") {
  const Model model = limited_sheet(3, 3, 0.95, 1.05);
  ProjectionProblem p = strain_problem(model, 0, model.X, scaled(model.X, 1.3, 1.0), 0.01);
  SolverSettings s;
  RescuedSolver solver(
      std::make_unique<FailingSolver>(), [s] { return make_solver("sdpa", s); }, 400);
  Points x;
  const SolveReport r = project(p, solver, s, x);
  CHECK(r.status == SolveStatus::Optimal);
  CHECK(r.rescued >= 1);
  CHECK(r.solver == "failing");
  CHECK(r.max_violation <= kStrainHeld);
}

TEST_CASE("infeasible: pins pulled past the limits are named with the distance asked and allowed", "[step][verdict]") {
  // two opposite corners of a 4x4 unit sheet (rest diagonal sqrt(2) m) pinned 2 sqrt(2) m apart;
  // the limits allow at most 1.05 sqrt(2) m
  SheetSpec spec;
  spec.cells = {4, 4};
  spec.limits = std::array<double, 2>{0.95, 1.05};
  SimDef def = sheet_def(spec);
  PinDef a, b;
  a.name = "near";
  a.vertices = {0};
  b.name = "far";
  b.vertices = {24};
  def.pins = {a, b};
  def.gravity = Vec3::Zero();
  const Model model = build_model(def);
  State s = initial_state(model);
  set_pin_transform(model, s, 1, PinTransform{Vec3(1, 1, 0)});
  Stepper stepper(model);
  try {
    stepper.step(model, s);
    FAIL("the step did not fail");
  } catch (const StepError& e) {
    const std::string m = e.what();
    INFO(m);
    CHECK(e.stage == "strain");
    CHECK(m.find("ipm infeasible: pin 'far' (vertex 24) and pin 'near' (vertex 0) are asked to be 2.828 m apart; "
                 "the strain limits allow at most 1.485 m (s_max 1.05 times their 1.414 m along the rest mesh)") !=
          std::string::npos);
    // proven: the relaxation without the frame-built lower LMIs is infeasible too (solver.cpp)
    CHECK(
        m.find("even the upper limits, pins and rows alone cannot all be met (certified to a relative residual of ") !=
        std::string::npos);
  }
  // pulled apart within the limits: a feasible step, no explanation needed
  State ok = initial_state(model);
  set_pin_transform(model, ok, 1, PinTransform{Vec3(0.02, 0.02, 0)});
  CHECK(stepper.step(model, ok).verdict.held());
}

TEST_CASE("strain: an edge turned 0.3 pi in one step holds whole with the frames of the upper-limit relaxation",
          "[step][verdict]") {
  // Neither the targets' frames nor the step start's admit the lower limits' convex subset for a
  // turn this large; those of a solution of the upper limits and pins alone do (solver.cpp,
  // project()). Before that retry, this step failed whole as "infeasible" and needed two substeps.
  SimDef def = twisted_sheet();
  def.substeps.enabled = false;
  const PinTransform turn = edge_turn(0.3);
  const Model model = build_model(def);
  State s = initial_state(model);
  set_pin_transform(model, s, 1, turn);
  Stepper stepper(model);
  const StepReport r = stepper.step(model, s);
  INFO(r.verdict.broken());
  CHECK(r.verdict.held());
  CHECK(r.limiting.numerics.relaxed_frames > 0);
  const bool named = std::any_of(r.verdict.used.begin(), r.verdict.used.end(), [](const std::string& u) {
    return u.find("strain: ") == 0 && u.find("frames from a solution of the upper limits") != std::string::npos;
  });
  CHECK(named);
}

TEST_CASE(
    "strain: a later local pass whose target frames admit nothing takes the frames of the positions the earlier passes "
    "left",
    "[step][verdict]") {
  // stability/twist_half_turn.lua's sheet turned 0.1 pi a step up to 0.7 of the half turn (the
  // pins move at the start of the step after they are set). In the last step the zones of the
  // first passes meet their limits, but their merged zone admits nothing in its targets' frames;
  // in the frames of the positions the earlier passes left it holds at once, without the frames
  // of the upper-limit relaxation (measured: 177 ipm iterations in the step against 225).
  SimDef def = twisted_sheet();
  def.substeps.enabled = false;
  const Model model = build_model(def);
  State s = initial_state(model);
  Stepper stepper(model);
  StepReport r;
  for (int k = 1; k <= 7; ++k) {
    set_pin_transform(model, s, 1, edge_turn(0.1 * k));
    r = stepper.step(model, s);
    INFO("step " << k << ": " << r.verdict.broken());
    REQUIRE(r.verdict.held());
  }
  CHECK(r.limiting.zones > 1);  // passes that grew zones: the case this is for
  CHECK(r.limiting.numerics.relaxed_frames == 0);
}

TEST_CASE("substeps: an edge turned 0.6 pi in one step fails whole and holds in two substeps", "[step][verdict]") {
  // No frames tried admit the whole step's lower limits (not a proof that none exist, and the
  // message says so); two substeps, the edge turned rigidly along its rotation, each meet every
  // guarantee.
  SimDef def = twisted_sheet();
  const PinTransform turn = edge_turn(0.6);
  {
    def.substeps.enabled = false;
    const Model model = build_model(def);
    State s = initial_state(model);
    set_pin_transform(model, s, 1, turn);
    Stepper stepper(model);
    CHECK_THROWS_AS(stepper.step(model, s), StepError);
  }
  def.substeps.enabled = true;
  const Model model = build_model(def);
  State s = initial_state(model);
  set_pin_transform(model, s, 1, turn);
  Stepper stepper(model);
  const StepReport r = stepper.step(model, s);
  INFO(r.verdict.broken());
  CHECK(r.substeps == 2);
  CHECK(r.verdict.held());
  REQUIRE_FALSE(r.verdict.used.empty());
  CHECK(r.verdict.used.back().find("substeps: 2 (the full step: mesh 'sheet': ipm infeasible") == 0);
  CHECK(r.verdict.used.back().find("the limits themselves are not proven infeasible") != std::string::npos);
  CHECK(s.step == 1);
  CHECK(s.t == model.dt);
  // the edge ended where the script put it
  const PinGroup& right = model.pins[1];
  for (size_t i = 0; i < right.vertices.size(); ++i)
    CHECK((s.x.row(right.vertices[i]) - s.target.row(right.vertices[i])).norm() < 1e-12);
}

TEST_CASE("verdict: stiff materials hold every guarantee and gain no energy", "[step][verdict]") {
  // The stability matrix's stiff cells, small enough for seconds: a 1e7 N/m sheet hanging by two
  // corners and a strain-limited cantilever of 2e11 Pa at Poisson 0.49 (one end held), limits
  // [0.95, 1.05], released from rest with no damping. Every step's verdict holds, and with no
  // driving input the energy never rises above its start by more than 1e-9 J (Newton's
  // tolerance on these steps). Both pass with the mass metric too (checked once by hand); the
  // metric's own effect is held by the step test "the strain stage reports the energy".
  auto run = [](SimDef d, int steps) {
    const Model model = build_model(d);
    Stepper stepper(model);
    State s = initial_state(model);
    const double e0 = mechanical_energy(model, s);
    double rise = 0;
    for (int k = 0; k < steps; ++k) {
      const StepReport r = stepper.step(model, s);
      INFO("step " << k << ": " << r.verdict.broken());
      CHECK(r.verdict.held());
      CHECK(r.verdict.max_violation <= kStrainHeld);
      CHECK(s.x.allFinite());
      rise = std::max(rise, r.energy - e0);
    }
    return rise;
  };
  SheetSpec spec;
  spec.plane = Plane::XZ;
  spec.center = Vec3(0, 1, 0);
  spec.limits = std::array<double, 2>{0.95, 1.05};
  SimDef sheet = sheet_def(spec);
  sheet.materials[0].cloth.stretch = 1e7;
  sheet.materials[0].cloth.shear = 1e6;
  sheet.pins.push_back(far_corners_pin(spec));
  sheet.dt = 0.01;
  CHECK(run(sheet, 20) <= 1e-9);

  SimDef bar;
  MaterialDef steel;
  steel.name = "steel";
  steel.kind = MaterialKind::Solid;
  steel.solid.young = 2e11;
  steel.solid.poisson = 0.49;
  steel.solid.density = 7800;
  steel.strain_limits = std::array<double, 2>{0.95, 1.05};
  bar.materials.push_back(steel);
  MeshDef md;
  md.name = "bar";
  md.source = MeshSource::Box;
  md.box.size = {0.5, 0.1, 0.1};
  md.box.resolution = {10, 2, 2};
  bar.meshes.push_back(md);
  bar.dt = 0.01;
  const Model probe = build_model(bar);
  PinDef held;
  held.name = "held";
  for (int i = 0; i < probe.num_vertices(); ++i)
    if (probe.X(i, 0) < -0.249) held.vertices.push_back(i);
  REQUIRE(!held.vertices.empty());
  bar.pins.push_back(held);
  CHECK(run(bar, 10) <= 1e-9);
}

TEST_CASE("verdict: a woven sheet keeps its threads' limits and shears where isotropic limits forbid it",
          "[step][verdict]") {
  // The soft sheet above (5 N/m, so that gravity alone would stretch it far past its limits),
  // its threads at [0.99, 1.01] along and across its rest x axis and shear up to 0.25. Every step
  // holds every guarantee, with the verdict measuring the threads and the shear; the threads end
  // at their limits, and the sheet shears: its singular values leave [0.99, 1.01], which the
  // isotropic limits of the same numbers would forbid.
  SimDef d = soft_hanging_sheet(0.99, 1.01, "ipm");
  AnisotropicLimits a;
  a.warp = {0.99, 1.01};
  a.weft = {0.99, 1.01};
  a.shear = 0.25;
  d.materials[0].anisotropic = a;
  const Model model = build_model(d);
  Stepper stepper(model);
  State s = initial_state(model);
  double sigma_lo = 1, sigma_hi = 1;
  std::array<double, 3> threads{1, 1, 0};
  for (int k = 0; k < 20; ++k) {
    const StepReport r = stepper.step(model, s);
    INFO("step " << k << ": " << r.verdict.broken());
    CHECK(r.verdict.held());
    CHECK(r.verdict.max_violation <= kStrainHeld);
    REQUIRE(r.strain.threads);
    threads = *r.strain.threads;
    CHECK(threads[0] >= 0.99 - kStrainHeld);
    CHECK(threads[1] <= 1.01 + kStrainHeld);
    CHECK(threads[2] <= 0.25 + kStrainHeld);
    sigma_lo = std::min(sigma_lo, r.strain.min_sigma);
    sigma_hi = std::max(sigma_hi, r.strain.max_sigma);
  }
  CHECK(threads[1] > 1.01 - 1e-4);  // the threads are at their limit: the limits are active
  CHECK((sigma_hi > 1.02 || sigma_lo < 0.98));
  // the same sheet sheared no further than a^T S b = 0.02 ends within a tighter band
  AnisotropicLimits tight = a;
  tight.shear = 0.02;
  d.materials[0].anisotropic = tight;
  const Model stiff = build_model(d);
  Stepper stepper2(stiff);
  State s2 = initial_state(stiff);
  for (int k = 0; k < 20; ++k) {
    const StepReport r = stepper2.step(stiff, s2);
    INFO("tight shear, step " << k << ": " << r.verdict.broken());
    CHECK(r.verdict.held());
    REQUIRE(r.strain.threads);
    CHECK((*r.strain.threads)[2] <= 0.02 + kStrainHeld);
  }
}
