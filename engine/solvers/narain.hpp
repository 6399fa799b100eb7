#pragma once
// `narain`: the augmented-Lagrangian strain limiting of Narain et al. 2012 as ARCSim does it
// (its optimization.cpp and strainlimiting.cpp), with ALGLIB's nonlinear conjugate gradients
// (mincg) as the inner solver; the paper's baseline (DESIGN.md section 4).
//
// Unknowns: every point that is neither fixed nor a triangle's auxiliary vertex (v[3] of a
// triangle element; a point that is also a vertex of another element or in a row is an unknown).
// Fixed points and auxiliary vertices stay at their targets: the method limits the triangle's own
// 3x2 gradient and has no use for the auxiliary vertex.
//
// Objective: sum_i mbar m_i |x_i - x*_i|^2 / 2 over the unknowns, mbar the mean of 1/m_i over them
// (ARCSim's inv_m, there over all nodes; it makes the weights of order one, which is what its fixed
// mu = 1e3 assumes; the auxiliary vertices' small masses would distort it, so they are left out).
// Multipliers start at 0 on every solve, warm or not; a warm solve starts the CG from x (when x
// has a finite row per point; otherwise from the targets).
//
// Constraints, in ARCSim's form and sign convention (sign +1: g >= 0, -1: g <= 0, 0: g = 0):
//   per triangle element and each singular value s_k (k = 1, 2) of its 3x2 gradient F[:, 0:2],
//     lower  g = sqrt(A) (s_k - s_min) >= 0   (when e.lower)
//     upper  g = sqrt(A) (s_k - s_max) <= 0   (when e.upper)
//     or, when both are imposed and s_min == s_max, one equality g = sqrt(A) (s_k - s_min) = 0;
//     A the rest area, 0.5 / |det Dm_inv| with Dm_inv = G.block(1, 0, 2, 2);
//   per tetrahedron element the same with the three singular values of F and sqrt(V) for the
//     weight, V = 1 / (6 |det Dm_inv|), Dm_inv = G.block(1, 0, 3, 3) (an ARCSim-derived
//     strainlimiting.cpp limits 3x3 face gradients the same way, 6 constraints per element). Like
//     ARCSim's triangles, this cannot see inversion: a flipped element with admissible singular
//     values satisfies every constraint;
//   per linear row with value v = sum_k c_k . x_{p_k}: v - lo >= 0 and v - hi <= 0 for the finite
//     bounds, one equality v - lo = 0 when lo == hi; unweighted (as ARCSim's glue/handle cons).
//
// Augmented Lagrangian (ARCSim's auglag_value_and_grad), fixed mu = settings.narain_mu:
//   L(x) = objective(x) + sum_j mu/2 clamp_j(g_j(x) + lambda_j/mu)^2,
//   clamp_j(c) = max(c, 0) for sign -1, min(c, 0) for sign +1, c for sign 0;
// multipliers from 0, after each sub-solve lambda_j <- clamp_j(lambda_j + mu g_j(x)). This is the
// Powell-Hestenes-Rockafellar function plus lambda_j^2/(2 mu) per constraint (a constant within a
// sub-solve): the same minimisers and gradients.
//
// Outer loop (ARCSim's augmented_lagrangian_method): sub-solves of at most settings.narain_inner
// CG iterations (ALGLIB stopping: epsg = 1e-6, epsf = 1e-12, epsx = 1e-6, ARCSim's OptOptions),
// each restarted from the last iterate with ARCSim's suggested first step 1e-3 * (number of
// unknowns), until the total reaches settings.max_iterations, or the violation falls to
// settings.tolerance, or a sub-solve makes no CG iteration (ARCSim's exit: typically the AL
// gradient is already below epsg, i.e. the AL has converged as far as these CG tolerances allow).
//
// Violation (stopping and report): max over elements of max(0, sigma_max - s_max, s_min - sigma_min)
// (check_problem's, in strain units, not weighted by area) and over rows of max(0, lo - v, v - hi).
// Status: Optimal only when that is <= tolerance at the end (the message says so if elements are
// flipped); IterationLimit when the CG budget ran out, or when a sub-solve made no iteration
// before the tolerance was met (ARCSim's exit: the AL gradient is below epsg; the message says
// which, with the final violation and flipped count); Infeasible only when nothing is free and the
// fixed points violate; NumericalFailure on a problem this method cannot take (validate() fails,
// zero-area element, mu <= 0) or a non-finite iterate, with x = the targets.
//
// Trace: one point at the start and one after every CG iteration that moved the iterate (ALGLIB's
// xrep callback; every sub-solve ends with one). Its
// statistics are by-products of the augmented-Lagrangian evaluation at the reported point, so the
// trace costs almost nothing; primal_residual holds the largest linear-row violation.
#include <memory>
#include <vector>

#include "engine/solvers/solver.hpp"

namespace taut {

std::unique_ptr<ProjectionSolver> make_narain_solver(const SolverSettings& s);

namespace narain {

// The augmented Lagrangian of one problem, exposed for tests (finite differences) and tools.
class AugmentedLagrangian {
 public:
  // Throws std::invalid_argument for an element without a positive finite rest area/volume.
  AugmentedLagrangian(const ProjectionProblem& p, double mu);

  int num_unknowns() const { return 3 * int(vars_.size()); }  // 3 per free point
  int num_constraints() const { return int(sign_.size()); }
  double mbar() const { return mbar_; }
  const std::vector<int>& free_points() const { return vars_; }

  // The unknowns from positions (free points' rows), and positions from the unknowns (other rows
  // of x are left as they are).
  void gather(const Points& x, double* u) const;
  void scatter(const double* u, Points& x) const;

  // Where an evaluation left the iterate, measured as check_problem would.
  struct Stats {
    double max_violation = 0;      // over elements
    double max_row_violation = 0;  // over rows
    int flipped = 0;
    double objective = 0;  // sum m_i |x_i - x*_i|^2 (projection_objective, without mbar or 1/2)
  };

  // L(u) and its gradient (grad: num_unknowns() values); fills stats() for u.
  double evaluate(const double* u, double* grad);
  // lambda_j <- clamp_j(lambda_j + mu g_j(u)); fills stats() for u.
  void update_multipliers(const double* u);
  const Stats& stats() const { return stats_; }
  std::vector<double>& multipliers() { return lambda_; }

 private:
  struct ElementCon {
    int k;         // singular value, ascending
    int sign;      // +1: g >= 0, -1: g <= 0, 0: g = 0
    double bound;  // s_min or s_max
  };
  struct RowCon {
    int row, sign;
    double bound;
  };
  enum class Pass { Evaluate, Update };
  double pass(const double* u, double* grad, Pass mode);

  const ProjectionProblem& p_;
  double mu_;
  double mbar_ = 1;
  std::vector<int> vars_;             // free point of each unknown triple
  std::vector<int> var_of_;           // per point: its index in vars_, or -1
  Eigen::VectorXd weight_;            // per free point: mbar m_i
  std::vector<double> sqrt_measure_;  // per element: sqrt(area) or sqrt(volume)
  std::vector<int> con_begin_;        // per element (+1): its range in cons_
  std::vector<ElementCon> cons_;
  std::vector<RowCon> row_cons_;
  std::vector<int> sign_;       // per constraint: element constraints, then row constraints
  std::vector<double> lambda_;  // multipliers, same order
  // gradient gather: per free point, the entries of elem_grad_ (4 e + slot) that touch it
  std::vector<int> adj_begin_, adj_;
  // scratch
  Points x_;
  std::vector<Vec3> elem_grad_;  // 4 per element
  std::vector<double> elem_value_, elem_violation_;
  std::vector<char> elem_flipped_;
  std::vector<double> row_value_;
  Stats stats_;
};

}  // namespace narain
}  // namespace taut
