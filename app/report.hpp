#pragma once
// report.json: one entry per step and a summary (docs/report.md).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/step/step.hpp"

namespace taut {

nlohmann::json step_json(const StepReport& r);
// The step's strain_limiting.status: the solver's, except that an optimal solve whose end state
// breaks the limits or turns an element over (after the collision stage) is "limits_broken".
std::string limiting_status(const StepReport& r);
nlohmann::json strain_json(const StrainStats& s);
// Numbers that JSON cannot hold (inf, NaN) become null.
nlohmann::json number_or_null(double v);
// The run summary's figures over every step, gathered from the typed step reports as they come
// (report.json's summary: wall_s, strain, newton_*, strain_limiting).
class RunSummary {
 public:
  void add(const StepReport& r);
  // A step that failed at `stage` (it has no report): counted as not optimal when its strain
  // stage failed.
  void add_failure(const std::string& stage);
  int steps() const { return int(step_s_.size()); }
  // steps whose verdict broke a guarantee
  int degraded() const { return degraded_; }
  // The figures above into `summary` (nothing when no step was taken).
  void write(nlohmann::json& summary) const;
  // Everything above, exactly (doubles keep their bits through CBOR), for checkpoints.
  nlohmann::json save() const;
  static RunSummary restore(const nlohmann::json& j);

 private:
  std::vector<double> step_s_;
  std::vector<std::vector<StageTime>> stage_s_;
  double max_sigma_ = -1e300, min_sigma_ = 1e300;  // a non-finite sigma counts as 0
  int max_flipped_ = 0, newton_total_ = 0, capped_ = 0;
  std::optional<double> violation_;
  bool limiting_ = false;  // the first step had a strain stage
  std::string limiting_solver_;
  long limiting_iterations_ = 0, limiting_rounds_ = 0;
  int not_optimal_ = 0;
  int global_steps_ = 0;  // steps whose strain projection was global (mode_used), auto mode's choice included
  int degraded_ = 0, contacts_broken_ = 0, inversion_broken_ = 0, strain_broken_ = 0;
  double worst_violation_ = 0;
  long rescued_strain_ = 0, rescued_collisions_ = 0;     // solves SDPA answered for ipm
  SolveNumerics numerics_strain_, numerics_collisions_;  // trouble the solves got past
};

// Writes through a temporary file renamed into place. Throws std::runtime_error.
void write_json(const std::string& path, const nlohmann::json& j);

}  // namespace taut
