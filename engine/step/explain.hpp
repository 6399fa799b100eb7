#pragma once
// Why a strain projection has no solution, in words a user reads (issue 17, part 3).
#include <string>

#include "engine/projection/problem.hpp"
#include "engine/step/model.hpp"

namespace taut {

// For an infeasible strain problem of mesh `mesh` (as strain_problem builds it: the mesh's
// vertices first): the pair of pinned vertices asked to be furthest apart beyond what the limits
// allow. No triangle stretches beyond s_max, so two points can be at most s_max times the length
// of any path between them in the rest mesh apart; the path used is the shortest along the rest
// mesh's edges, which makes the bound safe ("at most"), never optimistic. Empty when no pair is
// asked for more (the conflict is elsewhere: glue rows, compression, a crumpled start).
// With `slack` > 0 a pair asked for more than (1 - slack) times what the limits allow counts too:
// a numerical failure at the limit, where the feasible set has no interior.
std::string explain_pins(const Model& model, int mesh, const ProjectionProblem& p, double slack = 0);

}  // namespace taut
