#include "engine/collision/zone_projection.hpp"

#include "engine/registry.hpp"

namespace taut {

namespace {
// The response's rows must hold to within this share of the gap. A projection that ran out of
// passes may leave strain limits unmet (the next step's strain stage goes on from there) but not
// these: a row short by more than half the gap is found again, the same, by the next detection.
// One percent of the gap is far inside that and far outside the solver's tolerance.
constexpr double kRowSlack = 1e-2;
}  // namespace

ZoneProjection make_zone_projection() {
  ZoneProjection z;
  z.settings.tolerance = 1e-8;
  z.settings.max_iterations = 100;
  // One frame round per detection iteration: its solution meets every constraint, and further
  // rounds (which only lower the objective) would double the cost of every iteration.
  z.settings.max_rounds = 1;
  z.solver = make_solver("ipm", z.settings);
  z.local.rings = 2;
  z.local.ring_factor = 2;
  // rings 2, 4, 8, 16: a zone still violating its strain limits after that is kept as it is (the
  // contacts are met) and the next step's strain stage goes on from there; sdp first projects the
  // whole problem (LocalSettings::whole_when_exhausted, set in sdp.cpp)
  z.local.max_passes = 4;
  return z;
}

bool rows_met(const ProjectionProblem& p, size_t first, const Points& x, double gap) {
  for (size_t r = first; r < p.rows.size(); ++r)
    if (row_value(p.rows[r], x) < p.rows[r].lo - kRowSlack * gap) return false;
  return true;
}

}  // namespace taut
