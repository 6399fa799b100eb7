#include "app/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "app/util.hpp"

namespace taut {

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json strain_json(const StrainStats& s) {
  return {{"max_sigma", number_or_null(s.max_sigma)},
          {"min_sigma", number_or_null(s.min_sigma)},
          {"max_violation", s.max_violation ? number_or_null(*s.max_violation) : nlohmann::json(nullptr)},
          {"flipped", s.flipped}};
}

std::string limiting_status(const StepReport& r) {
  // the solver's status is a promise about the end state only while the end state keeps it
  const bool kept = r.verdict.strain && r.verdict.inversion;
  return r.limiting.status == SolveStatus::Optimal && !kept ? "limits_broken" : to_string(r.limiting.status);
}

nlohmann::json verdict_json(const StepVerdict& v) {
  nlohmann::json worst = nlohmann::json::array();
  for (const ElementBreach& b : v.worst)
    worst.push_back({{"mesh", b.mesh},
                     {b.triangle ? "triangle" : "tetrahedron", b.element},
                     {"sigma_min", number_or_null(b.sigma_min)},
                     {"sigma_max", number_or_null(b.sigma_max)},
                     {"violation", number_or_null(b.violation)},
                     {"flipped", b.flipped}});
  return {{"held", v.held()},
          {"contacts", v.contacts},
          {"inversion", v.inversion},
          {"strain", v.strain},
          {"remaining", v.remaining},
          {"flipped", v.flipped},
          {"max_violation", number_or_null(v.max_violation)},
          {"worst", worst},
          {"used", v.used}};
}

nlohmann::json step_json(const StepReport& r) {
  nlohmann::json wall = nlohmann::json::object();
  for (const auto& st : r.wall) wall[st.name] = st.seconds;
  wall["discarded"] = r.discarded;
  wall["total"] = r.total;
  nlohmann::json j = {{"step", r.step},
                      {"t", r.t},
                      {"substeps", r.substeps},
                      {"substeps_planned", r.substeps_planned},
                      {"energy_J", number_or_null(r.energy)},
                      {"wall_s", wall},
                      {"newton",
                       {{"iterations", r.newton.iterations},
                        {"converged", r.newton.converged},
                        {"stationary", r.newton.stationary},
                        {"capped", r.newton.capped},
                        {"update", number_or_null(r.newton.update)},
                        {"line_search_cuts", r.newton.line_search_cuts}}},
                      {"strain", strain_json(r.strain)},
                      {"verdict", verdict_json(r.verdict)}};
  if (r.limiting.active)
    j["strain_limiting"] = {{"solver", r.limiting.solver},
                            {"mode", r.limiting.mode},
                            {"mode_used", r.limiting.mode_used},
                            {"why_global", r.limiting.why_global},
                            {"zone_elements", r.limiting.zone_elements},
                            {"at_limit", r.limiting.at_limit},
                            {"status", limiting_status(r)},
                            {"solver_status", to_string(r.limiting.status)},
                            {"rescued", r.limiting.rescued},
                            {"shifted_factorisations", r.limiting.numerics.shifted},
                            {"shortened_steps", r.limiting.numerics.shortened},
                            {"iterations", r.limiting.iterations},
                            {"rounds", r.limiting.rounds},
                            {"zones", r.limiting.zones},
                            {"max_violation", number_or_null(r.limiting.max_violation)},
                            {"flipped", r.limiting.flipped},
                            {"objective", number_or_null(r.limiting.objective)},
                            {"message", r.limiting.message}};
  if (r.limiting.active && r.limiting.phases.total > 0) {
    const SolvePhases& ph = r.limiting.phases;
    j["strain_limiting"]["phases_s"] = {{"setup", ph.setup},       {"residuals", ph.residuals},
                                        {"check", ph.check},       {"scale", ph.scale},
                                        {"assemble", ph.assemble}, {"factor", ph.factor},
                                        {"solves", ph.solves},     {"directions", ph.directions},
                                        {"total", ph.total}};
  }
  if (r.collisions.active)
    j["collisions"] = {{"solver", r.collisions.solver},
                       {"detected", r.collisions.detected},
                       {"iterations", r.collisions.iterations},
                       {"remaining", r.collisions.remaining},
                       {"zones", r.collisions.zones},
                       {"failsafe", r.collisions.failsafe},
                       {"failsafe_zones", r.collisions.failsafe_zones},
                       {"solver_iterations", r.collisions.solver_iterations},
                       {"rescued", r.collisions.rescued},
                       {"shifted_factorisations", r.collisions.numerics.shifted},
                       {"shortened_steps", r.collisions.numerics.shortened},
                       {"message", r.collisions.message}};
  return j;
}

void RunSummary::add(const StepReport& r) {
  step_s_.push_back(r.total);
  stage_s_.push_back(r.wall);
  auto finite_or_zero = [](double v) { return std::isfinite(v) ? v : 0.0; };
  max_sigma_ = std::max(max_sigma_, finite_or_zero(r.strain.max_sigma));
  min_sigma_ = std::min(min_sigma_, finite_or_zero(r.strain.min_sigma));
  max_flipped_ = std::max(max_flipped_, r.strain.flipped);
  newton_total_ += r.newton.iterations;
  capped_ += r.newton.capped;
  if (r.strain.max_violation && std::isfinite(*r.strain.max_violation))
    violation_ = std::max(violation_.value_or(0), *r.strain.max_violation);
  if (step_s_.size() == 1) {
    limiting_ = r.limiting.active;
    limiting_solver_ = r.limiting.solver;
  }
  if (limiting_) {
    limiting_iterations_ += r.limiting.iterations;
    limiting_rounds_ += r.limiting.rounds;
    not_optimal_ += limiting_status(r) != "optimal";
    global_steps_ += r.limiting.mode_used.find("global") != std::string::npos;
  }
  if (!r.verdict.held()) {
    ++degraded_;
    contacts_broken_ += !r.verdict.contacts;
    inversion_broken_ += !r.verdict.inversion;
    strain_broken_ += !r.verdict.strain;
  }
  worst_violation_ = std::max(worst_violation_, r.verdict.max_violation);
  rescued_strain_ += r.limiting.rescued;
  rescued_collisions_ += r.collisions.rescued;
  numerics_strain_ += r.limiting.numerics;
  numerics_collisions_ += r.collisions.numerics;
}

void RunSummary::write(nlohmann::json& summary) const {
  if (step_s_.empty()) return;
  double sum = 0;
  for (double s : step_s_) sum += s;
  nlohmann::json per_stage = nlohmann::json::object();
  for (size_t k = 0; k < stage_s_.front().size(); ++k) {
    std::vector<double> v;
    for (const auto& st : stage_s_) v.push_back(st[k].seconds);
    per_stage[stage_s_.front()[k].name] = median(v);
  }
  const double n = double(step_s_.size());
  summary["wall_s"] = {
      {"steps_total", sum}, {"step_mean", sum / n}, {"step_median", median(step_s_)}, {"stage_median", per_stage}};
  summary["strain"] = {{"max_sigma", max_sigma_},
                       {"min_sigma", min_sigma_},
                       {"max_flipped", max_flipped_},
                       {"max_violation", violation_ ? nlohmann::json(*violation_) : nlohmann::json(nullptr)}};
  summary["verdicts"] = {{"held", steps() - degraded_},
                         {"degraded", degraded_},
                         {"contacts_broken", contacts_broken_},
                         {"inversion_broken", inversion_broken_},
                         {"strain_broken", strain_broken_},
                         {"max_violation", number_or_null(worst_violation_)}};
  summary["rescued"] = {{"strain", rescued_strain_}, {"collisions", rescued_collisions_}};
  summary["numerics"] = {
      {"strain", {{"shifted_factorisations", numerics_strain_.shifted}, {"shortened_steps", numerics_strain_.shortened}}},
      {"collisions",
       {{"shifted_factorisations", numerics_collisions_.shifted}, {"shortened_steps", numerics_collisions_.shortened}}}};
  summary["newton_iterations_mean"] = double(newton_total_) / n;
  summary["newton_capped_steps"] = capped_;
  if (limiting_)
    summary["strain_limiting"] = {{"solver", limiting_solver_},
                                  {"iterations_mean", double(limiting_iterations_) / n},
                                  {"rounds_mean", double(limiting_rounds_) / n},
                                  {"steps_not_optimal", not_optimal_},
                                  {"global_steps", global_steps_}};
}

void write_json(const std::string& path, const nlohmann::json& j) {
  const std::string tmp = path + ".part";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(tmp + ": cannot open for writing");
    out << j.dump(1) << '\n';
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw std::runtime_error(tmp + ": write failed (disk full?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot rename into place: " + ec.message());
}

}  // namespace taut
