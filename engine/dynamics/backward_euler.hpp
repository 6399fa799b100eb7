#pragma once
// Backward Euler as minimisation of the incremental potential
//   G(x) = sum_i m_i / (2 h^2) |x_i - xhat_i|^2 + U(x) + D(x),   xhat = x0 + h v0 + h^2 g,
// with U the elastic energies and D the damping potential
//   D(x) = sum_i alpha_i m_i / (2 h) |x_i - x0_i|^2 + sum_e beta_e / (2 h) (x - x0)_e^T K_e(x0) (x - x0)_e,
// solved by Newton's method with a backtracking line search and a sparse Cholesky factorisation
// (CHOLMOD) whose symbolic analysis is done once. Each iteration uses the exact Hessian where it is
// positive definite and the per-element PSD-projected one where it is not.
// Pinned vertices are eliminated: they sit at their targets.
#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "engine/step/model.hpp"

namespace taut {

struct NewtonReport {
  int iterations = 0;
  bool converged = false;
  bool stationary = false;  // converged by the decrease test, not the update test
  bool capped = false;      // stopped at max_iterations with G decreasing: the step is usable
  // newton.max_iterations = 1: one linearised solve per step (ARCSim's scheme, with our line
  // search), by request, so not `capped`
  bool linearised = false;
  double update = 0.0;     // m/s: largest |dx| / h of the last Newton update
  double objective = 0.0;  // J: G at the result
  int line_search_cuts = 0;
  int extrapolations = 0;  // iterations whose step was lengthened past 1 (newton.extrapolate)
  // factorisations of the projected Hessian because the exact one was not positive definite
  // (all of them when newton.exact_hessian is off)
  int projected_factorisations = 0;
  int factorisations = 0;  // Hessians factorised (the other iterations reused the last factor)
  std::string failure;     // set when Newton failed: no descent, factorisation or non-finite values
};

class BackwardEuler {
 public:
  explicit BackwardEuler(const Model& model);
  // x0, v0: state at the start of the step; target: positions of pinned vertices at its end.
  // x: candidate end-of-step positions.
  NewtonReport solve(const Model& model, const Points& x0, const Points& v0, const Points& target, Points& x);

  int free_dofs() const { return ndof_; }

 private:
  enum class Want { value, gradient, hessian };
  // G(x); the gradient in grad_ (and tri_g_, ...), and with Want::hessian the element Hessians
  double objective(const Model& model, const Points& x, Want want);
  // exact: add back what the per-element projections dropped
  void assemble(const Model& model, bool exact);
  bool factorize();
  void project_tets(const Model& model);

  std::vector<int> dof_;  // per vertex: first reduced unknown, or -1 when pinned
  int ndof_ = 0;
  Eigen::VectorXd alpha_;  // per vertex mass damping, 1/s
  Points x0_, xhat_;
  double h_ = 0;
  // per-element local derivatives of U + D at the current iterate
  std::vector<double> energy_;  // per triangle, then per tetrahedron
  std::vector<Vec9> tri_g_;
  std::vector<Mat9> tri_H_, tri_K0_;
  std::vector<Vec12> tet_g_;
  std::vector<Mat12> tet_H_, tet_K0_;
  // what the stress clamp left out of tri_H_ (negative semi-definite: N (x) I_3 for the 3 x 3 N
  // kept here); with newton.exact_hessian tet_H_ is exact and tet_proj_ its projection, formed
  // only when an iteration falls back to it (else tet_H_ is projected and tet_proj_ empty)
  std::vector<Mat3> tri_drop_;
  std::vector<Mat12> tet_proj_;
  bool tets_projected_ = false;  // tet_proj_ holds the projections of the current tet_H_
  std::vector<Vec12> hinge_g_;
  std::vector<Mat12> hinge_H_;  // constant
  Eigen::VectorXd grad_;        // reduced gradient
  std::vector<Eigen::Triplet<double>> triplets_;
  std::vector<int> slot_;     // per run of a 3 x 3 block in one column: where its first entry sits in H_
  std::vector<double> base_;  // H_'s values with only the mass and bending terms, for dt = base_h_
  double base_h_ = -1;
  size_t base_runs_ = 0;  // the runs those terms take
  Eigen::SparseMatrix<double> H_;
  Eigen::CholmodDecomposition<Eigen::SparseMatrix<double>, Eigen::Upper> llt_;  // reads H_'s upper triangle
  bool analysed_ = false;
};

}  // namespace taut
