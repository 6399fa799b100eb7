#include "engine/step/stages.hpp"
#include "engine/step/verdict.hpp"

namespace taut {

void measure_stage(const Model& model, State& state, StepContext& ctx, StepReport& r) {
  measure_strain(model, state.x, ctx.ref_normals, state.tri_strain, state.tet_strain, r.strain);
  if (r.strain.max_violation.value_or(0.0) <= kValidViolation && r.strain.flipped == 0)
    state.last_valid = {state.x, state.step};
  r.verdict = check_step(model, state, r);
  r.energy = mechanical_energy(model, state);
  if (model.strict && !r.verdict.held())
    throw StepError(r.step, r.verdict.stage(), r.verdict.broken() + " (strict)");
}

}  // namespace taut
