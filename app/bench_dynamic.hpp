#pragma once
// `taut bench strain`'s dynamic cases (issue 18): hanging sheets stepped in local, global and auto
// mode, the strain stage's cost per step (bench_dynamic.cpp).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace taut {

struct DynamicCase {
  std::string name, description;
  int cells = 32;  // the square sheet's cells per side (2 triangles each)
  double lo = 0.95, hi = 1.05;
  double density = 0.1;  // kg/m^2
  int steps = 40;
  double budget_s = 300;  // wall seconds per run, after which it stops (reported as stopped)
};

std::vector<DynamicCase> dynamic_cases(bool quick);
// Runs the case in each mode `repeats` times, one after the other; writes DIR/scenes/CASE_MODE.lua
// and DIR/traces/CASE_MODE.csv (the last run's steps). Sets `failed` when a run fails.
nlohmann::json run_dynamic_case(const DynamicCase& c, const std::filesystem::path& out, int repeats, bool& failed);

}  // namespace taut
