#pragma once
// `ipm`: our primal-dual interior-point method for the projection problem (DESIGN.md section 4).
//
//   minimise 1/2 sum_i m_i |x_i - x*_i|^2   s.t.  S_b(x) = A_b x + C_b  in K_b  for every block b,
//
// with K_b the PSD cone of a 6x6 (upper) or 3x3 (lower) strain LMI, or the non-negative half-line
// of one side of a linear row. Infeasible start, Nesterov-Todd scaling, Mehrotra predictor-corrector
// (CVXOPT's coneqp is the reference for the equations). Each iteration solves the normal equations
//   (M + sum_b A_b^T H_b A_b) dx = r,   H_b(U) = W_b^-1 U W_b^-1,
// assembled per element into a sparse matrix whose pattern is analysed once and factored by CHOLMOD.
// Points that only one element touches (a triangle's auxiliary vertex) are eliminated inside that
// element first, so the factored matrix has three unknowns per shared mesh vertex.
#include <memory>

#include "engine/solvers/solver.hpp"

namespace taut {

std::unique_ptr<ProjectionSolver> make_ipm_solver(const SolverSettings& s);

}  // namespace taut
