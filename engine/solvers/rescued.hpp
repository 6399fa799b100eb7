#pragma once
// A composite solver: a primary whose numerical failures on small problems are solved again by a
// second solver (the registry's "ipm" is ipm rescued by SDPA). Reports carry the primary's name;
// the message says when the rescue answered.
#include <functional>
#include <memory>
#include <string>

#include "engine/solvers/solver.hpp"

namespace taut {

class RescuedSolver : public ProjectionSolver {
 public:
  using Factory = std::function<std::unique_ptr<ProjectionSolver>()>;
  // Problems of more than max_size elements and rows are not rescued (the rescue is far slower);
  // the rescue is made at its first use.
  RescuedSolver(std::unique_ptr<ProjectionSolver> primary, Factory make_rescue, size_t max_size)
      : primary_(std::move(primary)), make_rescue_(std::move(make_rescue)), max_size_(max_size) {}
  std::string name() const override { return primary_->name(); }
  SolveReport solve(const ProjectionProblem& p, Points& x, bool warm) override;
  bool uses_frames() const override { return primary_->uses_frames(); }
  bool refines() const override { return primary_->refines(); }
  SolveReport solve_loose(const ProjectionProblem& p, Points& x, bool warm, double tolerance) override;
  SolveReport refine(const ProjectionProblem& p, Points& x) override;
  std::vector<double> save_duals() const override { return primary_->save_duals(); }
  void restore_duals(const std::vector<double>& d) override { primary_->restore_duals(d); }
  // (a rescued solve's report says so; its caller does not take the primary's duals then)
  bool lower_duals(const ProjectionProblem& p, std::vector<Mat3>& z) const override {
    return primary_->lower_duals(p, z);
  }

 private:
  SolveReport rescued(const ProjectionProblem& p, Points& x, SolveReport r);  // r: the primary's
  std::unique_ptr<ProjectionSolver> primary_, rescue_;
  Factory make_rescue_;
  size_t max_size_;
};

}  // namespace taut
