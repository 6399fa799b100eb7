#pragma once
// Numbers in the step's messages (verdicts, substep plans, infeasibility reasons): printf's %g.
#include <cstdio>
#include <string>

namespace taut {

inline std::string format_g(double v, int digits = 3) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace taut
