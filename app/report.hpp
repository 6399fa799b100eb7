#pragma once
// report.json: one entry per step and a summary (docs/report.md).
#include <nlohmann/json.hpp>
#include <string>

#include "engine/step/step.hpp"

namespace taut {

nlohmann::json step_json(const StepReport& r);
nlohmann::json strain_json(const StrainStats& s);
// Numbers that JSON cannot hold (inf, NaN) become null.
nlohmann::json number_or_null(double v);
// Writes through a temporary file renamed into place. Throws std::runtime_error.
void write_json(const std::string& path, const nlohmann::json& j);

}  // namespace taut
