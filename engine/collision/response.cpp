#include "engine/collision/response.hpp"
#include "engine/stop.hpp"

#include <algorithm>
#include <map>

#include "engine/collision/failsafe.hpp"
#include "engine/registry.hpp"
#include "engine/timer.hpp"

namespace taut {

namespace {

// The contacts gathered in a step, by pair: a pair found again unchanged (the same weights,
// normal and gap) adds nothing but a copy of its row, which only makes the projection worse
// conditioned.
using ContactIndex = std::map<std::array<int, 6>, std::vector<int>>;
// "Unchanged": weights and normal equal to rounding (they are O(1)), the gap to rounding of a
// millimetre-scale length.
constexpr double kSameWeight = 1e-12, kSameGap = 1e-15;
void add_new(std::vector<Contact>& all, const std::vector<Contact>& found, ContactIndex& seen) {
  auto same = [](const Contact& a, const Contact& b) {
    for (int k = 0; k < 4; ++k)
      if (std::abs(a.w[k] - b.w[k]) > kSameWeight || (a.p[k].vertex < 0 && a.p[k].end != b.p[k].end)) return false;
    return (a.normal - b.normal).cwiseAbs().maxCoeff() <= kSameWeight && std::abs(a.gap - b.gap) <= kSameGap;
  };
  for (const Contact& c : found) {
    std::vector<int>& list =
        seen[{int(c.kind), c.obstacle, c.p[0].vertex, c.p[1].vertex, c.p[2].vertex, c.p[3].vertex}];
    if (std::any_of(list.begin(), list.end(), [&](int i) { return same(all[i], c); })) continue;
    list.push_back(int(all.size()));
    all.push_back(c);
  }
}

}  // namespace

CollisionHandler::CollisionHandler(const Model& model)
    : def_(*model.collisions), geom_(collision_geometry(model)), response_(make_response(def_)) {}

void CollisionHandler::handle(const Model& model, const Points& x0, Points& x, const std::vector<Pose>& p0,
                              const std::vector<Pose>& p1, CollisionReport& r) {
  const Stopwatch total;
  r = CollisionReport{};
  r.active = true;
  response_->start_step();
  r.solver = def_.response;
  const Points target = x;
  const DetectOptions det{def_.thickness / 2, def_.thickness, def_.self};
  std::vector<Contact> all, pending;
  ContactIndex seen;
  std::string why;  // why the loop ended with contacts
  for (int it = 0;; ++it) {
    check_stop();
    Stopwatch clock;
    std::vector<Contact> found = detect_contacts(model, geom_, x0, x, p0, p1, det);
    r.ccd_s += clock.seconds();
    if (found.empty()) break;
    if (it == def_.max_iterations) {
      why =
          std::to_string(found.size()) + " contacts left after " + std::to_string(def_.max_iterations) + " iterations";
      pending = std::move(found);
      break;
    }
    r.detected += int(found.size());
    r.iterations += 1;
    add_new(all, found, seen);
    const bool ok = response_->project(model, x0, target, all, x, r);
    if (!ok) {  // no projection meets every constraint: the fail-safe takes over from here
      why = r.message + " in iteration " + std::to_string(r.iterations);
      clock.restart();
      pending = detect_contacts(model, geom_, x0, x, p0, p1, det);
      r.ccd_s += clock.seconds();
      break;
    }
  }
  if (!pending.empty()) {
    if (!def_.failsafe) {
      r.error = why + " (collisions.failsafe is off)";
    } else {
      all.insert(all.end(), pending.begin(), pending.end());
      const bool cleared = rigid_impact_zones(model, geom_, det, x0, x, p0, p1, all, r);
      r.message = "rigid impact zones (" + why + ")" + (cleared ? "" : ": they did not clear every contact");
    }
  }
  // the independent check: every pair over the whole step, from the start to the final positions
  const Stopwatch clock;
  // (convex obstacles through their circumscribed meshes, not the libccd calls the response used)
  const DetectOptions check{0.0, 0.0, def_.self, true};
  r.remaining = int(detect_contacts(model, geom_, x0, x, p0, p1, check).size());
  r.ccd_s += clock.seconds();
  if (r.remaining > 0 && !def_.allow_remaining && r.error.empty())
    r.error = std::to_string(r.remaining) + " contacts remain after the response" +
              (r.message.empty() ? "" : " (" + r.message + ")");
  r.response_s = total.seconds() - r.ccd_s;
  contacts_ = std::move(all);
}

}  // namespace taut
