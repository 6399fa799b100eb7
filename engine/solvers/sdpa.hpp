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

 private:
  SolverSettings settings_;
};

std::unique_ptr<ProjectionSolver> make_sdpa_solver(const SolverSettings& s);

}  // namespace taut
