#pragma once
// `sdpa`: the projection problem handed to SDPA 7.3, a standard primal-dual SDP solver (DESIGN.md
// section 4), with the objective written as one small LMI per point. The reference for correctness
// on small problems. SDPA's own headers stay inside sdpa.cpp (they say `using namespace std`).
#include <memory>
#include <string>

#include "engine/solvers/solver.hpp"

namespace taut {

class SdpaSolver : public ProjectionSolver {
 public:
  explicit SdpaSolver(const SolverSettings& s) : settings_(s) {}
  std::string name() const override { return "sdpa"; }
  // Throws std::invalid_argument for an inconsistent problem (validate()). `warm` is ignored:
  // SDPA starts from its own interior point (lambdaStar * I).
  SolveReport solve(const ProjectionProblem& p, Points& x, bool warm) override;
  bool uses_frames() const override { return true; }
  // The dual matrices of the lower LMI blocks of the last optimal solve, in ipm's units (they
  // price half the objective), so that project() prices frame rounds as it does with ipm.
  bool lower_duals(const ProjectionProblem& p, std::vector<Mat3>& z) const override {
    if (solved_ != &p || lower_z_.size() != p.elements.size()) return false;
    z = lower_z_;
    return true;
  }

 private:
  SolverSettings settings_;
  const ProjectionProblem* solved_ = nullptr;  // the problem lower_z_ belongs to (null: none)
  std::vector<Mat3> lower_z_;
};

std::unique_ptr<ProjectionSolver> make_sdpa_solver(const SolverSettings& s);

}  // namespace taut
