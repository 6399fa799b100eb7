#include "engine/registry.hpp"

#include <algorithm>
#include <stdexcept>

#include "engine/blas.hpp"
#include "engine/collision/iiz.hpp"
#include "engine/collision/sdp.hpp"
#include "engine/solvers/ipm.hpp"
#include "engine/solvers/narain.hpp"
#include "engine/solvers/rescued.hpp"
#include "engine/solvers/sdpa.hpp"

namespace taut {

namespace {

// ipm breaks down numerically on some nearly degenerate elements (as after a rigid-impact-zone
// fail-safe); SDPA, far slower, gives a second answer on problems up to this many elements and rows.
constexpr size_t kRescueSize = 400;

std::unique_ptr<ProjectionSolver> make_rescued_ipm(const SolverSettings& s) {
  return std::make_unique<RescuedSolver>(
      make_ipm_solver(s), [s] { return make_sdpa_solver(s); }, kRescueSize);
}

constexpr StrainSolverEntry kStrainSolvers[] = {
    {"ipm",
     "our interior-point method (SDPA rescues its numerical failures on small problems)",
     make_rescued_ipm,
     {true, true, true},
     true,
     true},
    {"sdpa", "SDPA 7.3, the reference SDP solver", make_sdpa_solver, {true, true, true}, true, true},
    {"narain",
     "Narain et al.'s strain limiting (ARCSim), the baseline: no guarantee",
     make_narain_solver,
     {false, false, false},
     false,
     false},
};

constexpr ResponseEntry kResponses[] = {
    {"sdp", "contact rows and determinant LMIs projected with the strain constraints (the paper's 4.2)",
     make_sdp_response, true, false},
    {"iiz", "Harmon et al.'s inelastic impact zones: contact rows alone (the baseline)", make_iiz_response, false,
     false},
    {"iiz+sl",
     "iiz, then the strain stage, then detection again, alternated until no contact is left and the limits hold "
     "(ARCSim's order: the pipeline a user would otherwise pick)",
     make_iiz_response, false, true},
};

constexpr StrainModeEntry kModes[] = {
    {"global", "one projection of the whole mesh", StrainMode::Global},
    {"local", "zones around the elements that break their limits (the paper's 5.1)", StrainMode::Local},
    {"auto", "local zones while they are cheaper than one global projection, else global (the default)",
     StrainMode::Auto},
};

template <class Entry>
const Entry* find(std::span<const Entry> table, std::string_view name) {
  auto it = std::find_if(table.begin(), table.end(), [&](const Entry& e) { return e.name == name; });
  return it == table.end() ? nullptr : &*it;
}

template <class Entry>
std::vector<std::string> names(std::span<const Entry> table) {
  std::vector<std::string> out;
  for (const Entry& e : table) out.emplace_back(e.name);
  return out;
}

}  // namespace

std::span<const StrainSolverEntry> strain_solvers() { return kStrainSolvers; }
const StrainSolverEntry* find_strain_solver(std::string_view name) { return find(strain_solvers(), name); }
std::vector<std::string> solver_names() { return names(strain_solvers()); }

std::unique_ptr<ProjectionSolver> make_solver(const std::string& name, const SolverSettings& s) {
  limit_blas_threads();
  if (const StrainSolverEntry* e = find_strain_solver(name)) return e->make(s);
  std::string known;
  for (const auto& n : solver_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown solver '" + name + "' (known: " + known + ")");
}

std::span<const ResponseEntry> collision_responses() { return kResponses; }
const ResponseEntry* find_response(std::string_view name) { return find(collision_responses(), name); }
std::vector<std::string> response_names() { return names(collision_responses()); }

std::unique_ptr<ContactResponse> make_response(const CollisionDef& def) {
  if (const ResponseEntry* e = find_response(def.response)) return e->make(def);
  throw std::invalid_argument("unknown collision response '" + def.response +
                              "' (known: " + quoted_names(response_names()) + ")");
}

std::span<const StrainModeEntry> strain_modes() { return kModes; }
const StrainModeEntry* find_strain_mode(std::string_view name) { return find(strain_modes(), name); }
std::vector<std::string> strain_mode_names() { return names(strain_modes()); }
std::string_view strain_mode_name(StrainMode mode) {
  for (const StrainModeEntry& e : strain_modes())
    if (e.mode == mode) return e.name;
  return "?";
}

std::string quoted_names(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += i + 1 == names.size() ? " or " : ", ";
    out += "\"" + names[i] + "\"";
  }
  return out;
}

}  // namespace taut
