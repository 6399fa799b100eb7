#include "app/report.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace taut {

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json strain_json(const StrainStats& s) {
  return {{"max_sigma", number_or_null(s.max_sigma)},
          {"min_sigma", number_or_null(s.min_sigma)},
          {"max_violation", s.max_violation ? number_or_null(*s.max_violation) : nlohmann::json(nullptr)},
          {"flipped", s.flipped}};
}

nlohmann::json step_json(const StepReport& r) {
  nlohmann::json wall = nlohmann::json::object();
  for (const auto& st : r.wall) wall[st.name] = st.seconds;
  wall["total"] = r.total;
  nlohmann::json j = {{"step", r.step},
                      {"t", r.t},
                      {"wall_s", wall},
                      {"newton",
                       {{"iterations", r.newton.iterations},
                        {"converged", r.newton.converged},
                        {"stationary", r.newton.stationary},
                        {"capped", r.newton.capped},
                        {"update", number_or_null(r.newton.update)},
                        {"line_search_cuts", r.newton.line_search_cuts}}},
                      {"strain", strain_json(r.strain)}};
  if (r.limiting.active)
    j["strain_limiting"] = {{"solver", r.limiting.solver},
                            {"mode", r.limiting.mode},
                            {"status", to_string(r.limiting.status)},
                            {"iterations", r.limiting.iterations},
                            {"rounds", r.limiting.rounds},
                            {"zones", r.limiting.zones},
                            {"max_violation", number_or_null(r.limiting.max_violation)},
                            {"flipped", r.limiting.flipped},
                            {"objective", number_or_null(r.limiting.objective)},
                            {"message", r.limiting.message}};
  if (r.collisions.active)
    j["collisions"] = {{"solver", r.collisions.solver},
                       {"detected", r.collisions.detected},
                       {"iterations", r.collisions.iterations},
                       {"remaining", r.collisions.remaining},
                       {"zones", r.collisions.zones},
                       {"failsafe", r.collisions.failsafe},
                       {"failsafe_zones", r.collisions.failsafe_zones},
                       {"solver_iterations", r.collisions.solver_iterations},
                       {"message", r.collisions.message}};
  return j;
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
