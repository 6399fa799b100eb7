#pragma once
// The one list of what a scene may name (docs/architecture.md): strain solvers, collision
// responses and strain-limiting modes, each with what it promises. The scene loader's checks,
// build_model, the step, the repl and the overlay's radio buttons all read these tables, so a new
// solver, response or mode is added here and nowhere else.
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "engine/collision/response.hpp"
#include "engine/solvers/solver.hpp"
#include "engine/step/model.hpp"

namespace taut {

// What a strain solver promises on every problem it is given (tests/engine/solvers/contract_test
// holds each backend to these).
struct SolverPromises {
  bool meets_limits = false;        // a feasible problem ends within its limits (the step fails if not)
  bool reports_infeasible = false;  // an infeasible problem ends as `infeasible`
  bool keeps_orientation = false;   // no element that starts unflipped ends flipped
};

struct StrainSolverEntry {
  std::string_view name, description;
  std::unique_ptr<ProjectionSolver> (*make)(const SolverSettings&);
  SolverPromises promises;
  bool takes_metric = false;  // solves in ProjectionProblem::metric (else in the masses alone)
  bool anisotropic = false;   // takes rank-one directional elements and frame rows (anisotropic limits)
};
std::span<const StrainSolverEntry> strain_solvers();
const StrainSolverEntry* find_strain_solver(std::string_view name);  // null when unknown
// Throws std::invalid_argument naming the known solvers for an unknown name.
std::unique_ptr<ProjectionSolver> make_solver(const std::string& name, const SolverSettings& s);
std::vector<std::string> solver_names();

struct ResponseEntry {
  std::string_view name, description;
  std::unique_ptr<ContactResponse> (*make)(const CollisionDef&);
  bool keeps_strain_limits;  // the response projects with the strain constraints (else the next step restores them)
  // the collision stage alternates the strain stage and this response until no contact is left
  // and the limits hold, or collisions.alternations (stage_collide.cpp)
  bool alternates_with_strain = false;
};
std::span<const ResponseEntry> collision_responses();
const ResponseEntry* find_response(std::string_view name);
// Throws std::invalid_argument for an unknown def.response.
std::unique_ptr<ContactResponse> make_response(const CollisionDef& def);
std::vector<std::string> response_names();

struct StrainModeEntry {
  std::string_view name, description;
  StrainMode mode;
};
std::span<const StrainModeEntry> strain_modes();
const StrainModeEntry* find_strain_mode(std::string_view name);
std::string_view strain_mode_name(StrainMode mode);
std::vector<std::string> strain_mode_names();

// Names for a message: "a" or "b"; "a", "b" or "c".
std::string quoted_names(const std::vector<std::string>& names);

}  // namespace taut
