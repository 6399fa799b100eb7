#pragma once
// The verdict of a step: whether each of the step's guarantees holds on its end state, checked
// independently of the solvers that produced it (docs/report.md, "verdict"):
//   contacts   no contact left: the collision stage's final detection pass over the whole step,
//              from the start to the end positions, at zero distance;
//   inversion  no element of a strain-limited mesh turned over: a triangle's normal against its
//              normal at the start of the step, a tetrahedron's det F <= 0;
//   strain     every enforced limit met: each element's singular values, as the report measures
//              them, within kStrainHeld of [s_min, s_max].
#include <string>
#include <vector>

#include "engine/step/model.hpp"
#include "engine/step/report.hpp"
#include "engine/step/state.hpp"

namespace taut {

// Within this of a limit, a singular value meets it: ipm and SDPA solve to 1e-8 in their own
// scaled measures, local mode accepts 1e-7; 1e-6 is above both and far below a visible stretch.
constexpr double kStrainHeld = 1e-6;
// The verdict names at most this many elements that break a guarantee, the worst first.
constexpr int kWorstElements = 5;

// The strain and inversion parts of a verdict (contacts held, nothing used), from element strains
// measured against the step's start normals; check_step adds the rest. The collide stage's iiz+sl
// alternation stops where this holds, so that it stops exactly where the step would.
StepVerdict check_strain(const Model& model, const std::vector<ElementStrain>& tris,
                         const std::vector<ElementStrain>& tets);
// The verdict of the step `r` that left `state` (its element strains measured against the step's
// start normals, as the measure stage does).
StepVerdict check_step(const Model& model, const State& state, const StepReport& r);

}  // namespace taut
