#include "app/report.hpp"

#include "app/provenance.hpp"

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
  nlohmann::json j = {{"max_sigma", number_or_null(s.max_sigma)},
                      {"min_sigma", number_or_null(s.min_sigma)},
                      {"max_violation", s.max_violation ? number_or_null(*s.max_violation) : nlohmann::json(nullptr)},
                      {"flipped", s.flipped}};
  if (s.threads)
    j["threads"] = {{"min_stretch", number_or_null((*s.threads)[0])},
                    {"max_stretch", number_or_null((*s.threads)[1])},
                    {"max_shear", number_or_null((*s.threads)[2])}};
  return j;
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
                      {"t", report_time(r.t)},
                      {"substeps", r.substeps},
                      {"substeps_planned", r.substeps_planned},
                      {"substeps_finest", r.substeps_finest},
                      {"energy_J", number_or_null(r.energy)},
                      {"wall_s", wall},
                      {"newton",
                       {{"iterations", r.newton.iterations},
                        {"converged", r.newton.converged},
                        {"stationary", r.newton.stationary},
                        {"capped", r.newton.capped},
                        {"linearised", r.newton.linearised},
                        {"update", number_or_null(r.newton.update)},
                        {"line_search_cuts", r.newton.line_search_cuts},
                        {"extrapolations", r.newton.extrapolations},
                        {"projected_factorisations", r.newton.projected_factorisations},
                        {"factorisations", r.newton.factorisations}}},
                      {"strain", strain_json(r.strain)},
                      {"verdict", verdict_json(r.verdict)}};
  if (r.limiting.active)
    j["strain_limiting"] = {{"solver", r.limiting.solver},
                            {"mode", r.limiting.mode},
                            {"mode_used", r.limiting.mode_used},
                            {"metric", r.limiting.metric},
                            {"why_global", r.limiting.why_global},
                            {"zone_elements", r.limiting.zone_elements},
                            {"at_limit", r.limiting.at_limit},
                            {"status", limiting_status(r)},
                            {"solver_status", to_string(r.limiting.status)},
                            {"rescued", r.limiting.rescued},
                            {"shifted_factorisations", r.limiting.numerics.shifted},
                            {"shortened_steps", r.limiting.numerics.shortened},
                            {"relaxed_frames", r.limiting.numerics.relaxed_frames},
                            {"iterations", r.limiting.iterations},
                            {"rounds", r.limiting.rounds},
                            {"single_round", r.limiting.single_round},
                            {"zones", r.limiting.zones},
                            {"max_violation", number_or_null(r.limiting.max_violation)},
                            {"flipped", r.limiting.flipped},
                            {"objective", number_or_null(r.limiting.objective)},
                            {"energy_change_J", number_or_null(r.limiting.energy_change)},
                            {"message", r.limiting.message}};
  if (r.limiting.active && r.limiting.phases.total > 0) {
    const SolvePhases& ph = r.limiting.phases;
    j["strain_limiting"]["phases_s"] = {{"setup", ph.setup},   {"residuals", ph.residuals},   {"check", ph.check},
                                        {"scale", ph.scale},   {"assemble", ph.assemble},     {"factor", ph.factor},
                                        {"solves", ph.solves}, {"directions", ph.directions}, {"total", ph.total}};
  }
  if (r.collisions.active)
    j["collisions"] = {{"solver", r.collisions.solver},
                       {"detected", r.collisions.detected},
                       {"resting", r.collisions.resting},
                       {"iterations", r.collisions.iterations},
                       {"remaining", r.collisions.remaining},
                       {"zones", r.collisions.zones},
                       {"whole_projections", r.collisions.whole_projections},
                       {"whole_kept", r.collisions.whole_kept},
                       {"whole_first", r.collisions.whole_first},
                       {"whole_held", r.collisions.whole_held},
                       {"failsafe", r.collisions.failsafe},
                       {"failsafe_zones", r.collisions.failsafe_zones},
                       {"solver_iterations", r.collisions.solver_iterations},
                       {"rescued", r.collisions.rescued},
                       {"shifted_factorisations", r.collisions.numerics.shifted},
                       {"shortened_steps", r.collisions.numerics.shortened},
                       {"relaxed_frames", r.collisions.numerics.relaxed_frames},
                       {"sticking", r.collisions.sticking},
                       {"sliding", r.collisions.sliding},
                       {"alternations", r.collisions.alternations},
                       {"alternation_strain_s", r.collisions.strain_s},
                       {"detection_passes", r.collisions.detection_passes},
                       {"detection_s", r.collisions.detection_s},
                       {"check_s", r.collisions.check_s},
                       {"resting_s", r.collisions.resting_s},
                       {"message", r.collisions.message}};
  if (r.collisions.active && !r.collisions.passes.empty()) {
    nlohmann::json passes = nlohmann::json::array();
    for (const CollisionPass& p : r.collisions.passes)
      passes.push_back({{"t_s", p.t_s},
                        {"contacts", p.contacts},
                        {"violation", p.violation},
                        {"flipped", p.flipped},
                        {"check", p.check}});
    j["collisions"]["passes"] = passes;
    j["collisions"]["trace_s"] = r.collisions.trace_s;
  }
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

void RunSummary::add_failure(const std::string& stage) {
  if (limiting_ || step_s_.empty()) not_optimal_ += stage == "strain";
}

nlohmann::json RunSummary::save() const {
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& st : stage_s_) {
    nlohmann::json one = nlohmann::json::array();
    for (const StageTime& t : st) one.push_back({t.name, t.seconds});
    stages.push_back(std::move(one));
  }
  return {{"step_s", step_s_},
          {"stage_s", stages},
          {"max_sigma", max_sigma_},
          {"min_sigma", min_sigma_},
          {"max_flipped", max_flipped_},
          {"newton_total", newton_total_},
          {"capped", capped_},
          {"violation", violation_ ? nlohmann::json(*violation_) : nlohmann::json(nullptr)},
          {"limiting", limiting_},
          {"limiting_solver", limiting_solver_},
          {"limiting_iterations", limiting_iterations_},
          {"limiting_rounds", limiting_rounds_},
          {"not_optimal", not_optimal_},
          {"global_steps", global_steps_},
          {"degraded", degraded_},
          {"contacts_broken", contacts_broken_},
          {"inversion_broken", inversion_broken_},
          {"strain_broken", strain_broken_},
          {"worst_violation", worst_violation_},
          {"rescued_strain", rescued_strain_},
          {"rescued_collisions", rescued_collisions_},
          {"numerics_strain", {numerics_strain_.shifted, numerics_strain_.shortened, numerics_strain_.relaxed_frames}},
          {"numerics_collisions",
           {numerics_collisions_.shifted, numerics_collisions_.shortened, numerics_collisions_.relaxed_frames}}};
}

RunSummary RunSummary::restore(const nlohmann::json& j) {
  RunSummary s;
  j.at("step_s").get_to(s.step_s_);
  for (const auto& one : j.at("stage_s")) {
    std::vector<StageTime> st;
    for (const auto& t : one) st.push_back({t.at(0).get<std::string>(), t.at(1).get<double>()});
    s.stage_s_.push_back(std::move(st));
  }
  j.at("max_sigma").get_to(s.max_sigma_);
  j.at("min_sigma").get_to(s.min_sigma_);
  j.at("max_flipped").get_to(s.max_flipped_);
  j.at("newton_total").get_to(s.newton_total_);
  j.at("capped").get_to(s.capped_);
  if (!j.at("violation").is_null()) s.violation_ = j.at("violation").get<double>();
  j.at("limiting").get_to(s.limiting_);
  j.at("limiting_solver").get_to(s.limiting_solver_);
  j.at("limiting_iterations").get_to(s.limiting_iterations_);
  j.at("limiting_rounds").get_to(s.limiting_rounds_);
  j.at("not_optimal").get_to(s.not_optimal_);
  j.at("global_steps").get_to(s.global_steps_);
  j.at("degraded").get_to(s.degraded_);
  j.at("contacts_broken").get_to(s.contacts_broken_);
  j.at("inversion_broken").get_to(s.inversion_broken_);
  j.at("strain_broken").get_to(s.strain_broken_);
  j.at("worst_violation").get_to(s.worst_violation_);
  j.at("rescued_strain").get_to(s.rescued_strain_);
  j.at("rescued_collisions").get_to(s.rescued_collisions_);
  j.at("numerics_strain").at(0).get_to(s.numerics_strain_.shifted);
  j.at("numerics_strain").at(1).get_to(s.numerics_strain_.shortened);
  j.at("numerics_collisions").at(0).get_to(s.numerics_collisions_.shifted);
  j.at("numerics_collisions").at(1).get_to(s.numerics_collisions_.shortened);
  // (checkpoints written before relaxed_frames was counted hold two figures)
  if (j.at("numerics_strain").size() > 2) j.at("numerics_strain").at(2).get_to(s.numerics_strain_.relaxed_frames);
  if (j.at("numerics_collisions").size() > 2)
    j.at("numerics_collisions").at(2).get_to(s.numerics_collisions_.relaxed_frames);
  return s;
}

void RunSummary::write(nlohmann::json& summary) const {
  if (step_s_.empty()) {
    if (not_optimal_ > 0) summary["strain_limiting"] = {{"steps_not_optimal", not_optimal_}};
    return;
  }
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
  summary["verdicts"] = {{"held", steps() - degraded_},         {"degraded", degraded_},
                         {"contacts_broken", contacts_broken_}, {"inversion_broken", inversion_broken_},
                         {"strain_broken", strain_broken_},     {"max_violation", number_or_null(worst_violation_)}};
  summary["rescued"] = {{"strain", rescued_strain_}, {"collisions", rescued_collisions_}};
  summary["numerics"] = {{"strain",
                          {{"shifted_factorisations", numerics_strain_.shifted},
                           {"shortened_steps", numerics_strain_.shortened},
                           {"relaxed_frames", numerics_strain_.relaxed_frames}}},
                         {"collisions",
                          {{"shifted_factorisations", numerics_collisions_.shifted},
                           {"shortened_steps", numerics_collisions_.shortened},
                           {"relaxed_frames", numerics_collisions_.relaxed_frames}}}};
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
  // replace: a file name or message that is not UTF-8 must not cost the report
  write_file_atomically(path, j.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
}

}  // namespace taut
