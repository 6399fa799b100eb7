#include "engine/collision/response.hpp"
#include "engine/stop.hpp"

#include <algorithm>
#include <map>

#include "engine/collision/failsafe.hpp"
#include "engine/measure/strain.hpp"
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
    : def_(*model.collisions),
      geom_(collision_geometry(model)),
      response_(make_response(def_)),
      friction_(has_friction(model)) {}

namespace {

double obstacle_friction(const Model& model, int k) {
  const double own = model.obstacles[size_t(k)].friction;
  return own >= 0 ? own : model.collisions ? model.collisions->friction : 0.0;
}

}  // namespace

void accumulate(CollisionReport& c, const CollisionReport& r) {
  const double before = c.ccd_s + c.response_s;
  for (CollisionPass p : r.passes) {
    p.t_s += before;
    c.passes.push_back(p);
  }
  c.active = c.active || r.active;
  if (c.solver.empty()) c.solver = r.solver;
  c.detected += r.detected;
  c.resting += r.resting;
  c.iterations += r.iterations;
  c.remaining = r.remaining;
  c.zones += r.zones;
  c.whole_projections += r.whole_projections;
  c.whole_kept += r.whole_kept;
  c.whole_first += r.whole_first;
  c.whole_held += r.whole_held;
  c.failsafe = c.failsafe || r.failsafe;
  c.failsafe_zones = std::max(c.failsafe_zones, r.failsafe_zones);
  c.solver_iterations += r.solver_iterations;
  c.rescued += r.rescued;
  c.numerics += r.numerics;
  c.contact_vertices = r.contact_vertices;  // the end state's
  c.sticking += r.sticking;
  c.sliding += r.sliding;
  c.ccd_s += r.ccd_s;
  c.detection_passes += r.detection_passes;
  c.detection_s += r.detection_s;
  c.check_s += r.check_s;
  c.resting_s += r.resting_s;
  c.response_s += r.response_s;
  c.alternations += r.alternations;
  c.strain_s += r.strain_s;
  c.trace_s += r.trace_s;
  if (!r.error.empty()) c.error = r.error;
  if (!r.message.empty()) c.message = r.message;
  if (!r.infeasible.empty()) c.infeasible = r.infeasible;
}

// Cloth against cloth: the scene's collisions.friction, where self pairs are tested.
double cloth_friction(const Model& model) {
  return model.collisions && model.collisions->self ? model.collisions->friction : 0.0;
}

bool has_friction(const Model& model) {
  for (int k = 0; k < int(model.obstacles.size()); ++k)
    if (obstacle_friction(model, k) > 0) return true;
  return cloth_friction(model) > 0;
}

FrictionCounts apply_friction(const Model& model, const Points& x0, const Points& before,
                              const std::vector<Contact>& contacts, const std::vector<Pose>& p0,
                              const std::vector<Pose>& p1, Points& x) {
  // per vertex, the contact that pushed it furthest (relative to what it touches): its normal,
  // push and the motion of the point it touches; for a cloth face, also the face's corners
  struct Touch {
    Vec3 normal = Vec3::Zero();
    double push = 0, mu = 0;
    Vec3 carried = Vec3::Zero();          // how far the obstacle moved the point the vertex touches
    std::array<int, 3> face{-1, -1, -1};  // a cloth face: its corners and the point's weights
    std::array<double, 3> w{0, 0, 0};
  };
  std::map<int, Touch> touch;
  const double mu_cloth = cloth_friction(model);
  for (const Contact& c : contacts) {
    const int v = c.p[0].vertex;
    if (v < 0 || model.pinned[size_t(v)]) continue;
    if (c.obstacle < 0) {
      // a cloth vertex on a cloth face: Bridson et al. 2002's rule on the pair's relative motion
      if (c.kind != Contact::Kind::VertexFace || !(mu_cloth > 0)) continue;
      Touch t;
      t.normal = c.normal;
      t.mu = mu_cloth;
      double push = c.normal.dot((x.row(v) - before.row(v)).transpose());
      for (int k = 1; k < 4; ++k) {
        const int f = c.p[size_t(k)].vertex;
        t.face[size_t(k - 1)] = f;
        t.w[size_t(k - 1)] = -c.w[size_t(k)];
        push -= t.w[size_t(k - 1)] * c.normal.dot((x.row(f) - before.row(f)).transpose());
      }
      t.push = push;
      if (push > 0 && push > touch[v].push) touch[v] = t;
      continue;
    }
    Vec3 carried = Vec3::Zero();
    if (c.kind == Contact::Kind::Plane) {
      const Pose &a = p0[size_t(c.obstacle)], &b = p1[size_t(c.obstacle)];
      const Vec3 s = x0.row(v).transpose();
      carried = b.apply(a.R.transpose() * (s - a.t)) - s;
    } else if (c.kind == Contact::Kind::VertexFace && c.p[1].vertex < 0 && c.p[2].vertex < 0 && c.p[3].vertex < 0) {
      for (int k = 1; k < 4; ++k) carried -= c.w[size_t(k)] * (c.p[size_t(k)].end - c.p[size_t(k)].start);
    } else {
      continue;
    }
    const double push = c.normal.dot((x.row(v) - before.row(v)).transpose());
    const double mu = obstacle_friction(model, c.obstacle);
    if (!(push > 0) || !(mu > 0)) continue;
    Touch& t = touch[v];
    if (push > t.push) t = {c.normal, push, mu, carried};
  }
  FrictionCounts out;
  for (const auto& [v, t] : touch) {
    if (!(t.push > 0)) continue;
    Vec3 carried = t.carried;  // a cloth face: how far its point has moved, now (earlier vertices may have moved it)
    if (t.face[0] >= 0) {
      for (int k = 0; k < 3; ++k)
        carried += t.w[size_t(k)] * (x.row(t.face[size_t(k)]) - x0.row(t.face[size_t(k)])).transpose();
    }
    const Vec3 d = (x.row(v) - x0.row(v)).transpose() - carried;  // motion relative to what it touches
    const Vec3 tangential = d - t.normal.dot(d) * t.normal;
    const double len = tangential.norm(), budget = t.mu * t.push;
    const Vec3 take = len <= budget ? tangential : Vec3((budget / len) * tangential);
    ++(len <= budget ? out.sticking : out.sliding);
    if (t.face[0] < 0) {
      x.row(v) -= take.transpose();
      continue;
    }
    // shared as an impulse between the vertex and the face's corners (pinned corners take none),
    // so that the pair's relative motion changes by `take` and its momentum is kept
    double inv = 1.0 / model.mass[v];
    for (int k = 0; k < 3; ++k) {
      const int f = t.face[size_t(k)];
      if (!model.pinned[size_t(f)]) inv += t.w[size_t(k)] * t.w[size_t(k)] / model.mass[f];
    }
    x.row(v) -= (1.0 / model.mass[v] / inv) * take.transpose();
    for (int k = 0; k < 3; ++k) {
      const int f = t.face[size_t(k)];
      if (!model.pinned[size_t(f)]) x.row(f) += (t.w[size_t(k)] / model.mass[f] / inv) * take.transpose();
    }
  }
  return out;
}

void CollisionHandler::handle(const Model& model, const Points& x0, Points& x, const std::vector<Pose>& p0,
                              const std::vector<Pose>& p1, CollisionReport& r) {
  const Stopwatch total;
  r = CollisionReport{};
  r.active = true;
  response_->start_step();
  r.solver = def_.response;
  const DetectOptions det{def_.thickness / 2, def_.thickness, def_.self};
  std::vector<Contact> all;
  ContactIndex seen;
  // collisions.trace: one point per detection pass, its strain measured on the positions it saw
  Points ref_normals;
  if (def_.trace) ref_normals = triangle_normals(model, x0);
  auto record = [&](int contacts, bool check) {
    if (!def_.trace) return;
    CollisionPass pass;
    pass.t_s = total.seconds() - r.trace_s;  // the stage's own time: the measuring is in no figure
    const Stopwatch measuring;
    pass.contacts = contacts;
    pass.check = check;
    std::vector<ElementStrain> tris, tets;
    StrainStats stats;
    measure_strain(model, x, ref_normals, tris, tets, stats);
    pass.violation = stats.max_violation.value_or(0.0);
    pass.flipped = stats.flipped;
    r.passes.push_back(pass);
    r.trace_s += measuring.seconds();
  };
  // detect and project from `target` until detection finds nothing (or the fail-safe)
  auto resolve = [&](const Points& target) {
    std::vector<Contact> pending;
    std::string why;  // why the loop ended with contacts
    for (int it = 0;; ++it) {
      check_stop();
      Stopwatch clock;
      std::vector<Contact> found = detect_contacts(model, geom_, x0, x, p0, p1, det);
      const double took = clock.seconds();
      r.ccd_s += took;
      r.detection_s += took;
      r.detection_passes += 1;
      record(int(found.size()), false);
      if (found.empty()) break;
      if (it == def_.max_iterations) {
        why = std::to_string(found.size()) + " contacts left after " + std::to_string(def_.max_iterations) +
              " iterations";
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
        const double took = clock.seconds();
        r.ccd_s += took;
        r.detection_s += took;
        r.detection_passes += 1;
        record(int(pending.size()), false);
        break;
      }
    }
    if (!pending.empty()) {
      if (!def_.failsafe) {
        if (r.error.empty()) r.error = why + " (collisions.failsafe is off)";
      } else {
        all.insert(all.end(), pending.begin(), pending.end());
        const bool cleared = rigid_impact_zones(model, geom_, det, x0, x, p0, p1, all, r);
        r.message = "rigid impact zones (" + why + ")" + (cleared ? "" : ": they did not clear every contact");
      }
    }
  };
  const Points target = x;
  // layers resting on each other get their rows first, so that the first detection already sees
  // the upper one held over the lower one (resting_contacts in detect.hpp says why)
  if (def_.self && def_.resting) {
    const Stopwatch clock;
    // within 1.5 thicknesses: a layer the last step left at the gap is caught too (at exactly the
    // gap it would otherwise sag freely every other step, and slip there under friction)
    std::vector<Contact> rest = resting_contacts(geom_, x0, 1.5 * def_.thickness, def_.thickness);
    const double took = clock.seconds();
    r.ccd_s += took;
    r.resting_s += took;
    r.resting = int(rest.size());
    if (!rest.empty()) {
      add_new(all, rest, seen);
      // where no projection meets them all, detection goes on from the target as without them
      const std::string message = r.message;
      if (!response_->project(model, x0, target, all, x, r)) {
        x = target;
        r.message = message;
      }
    }
  }
  resolve(target);
  // Friction moves vertices along their contacts after the projection that met every limit and
  // row; a sticking vertex whose neighbours slide would strain them, so the frictional positions
  // are projected again (from themselves, with every contact of the step) before the check.
  if (friction_ && r.error.empty()) {
    const FrictionCounts fc = apply_friction(model, x0, target, all, p0, p1, x);
    r.sticking = fc.sticking;
    r.sliding = fc.sliding;
    if (fc.sticking + fc.sliding > 0) {
      const Points frictional = x;
      if (!response_->project(model, x0, frictional, all, x, r)) x = frictional;  // friction implies contacts
      resolve(frictional);
    }
  }
  // the independent check: every pair over the whole step, from the start to the final positions
  const Stopwatch clock;
  // (convex obstacles through their circumscribed meshes, not the libccd calls the response used)
  const DetectOptions check{0.0, 0.0, def_.self, true};
  r.remaining = int(detect_contacts(model, geom_, x0, x, p0, p1, check).size());
  const double took = clock.seconds();
  r.ccd_s += took;
  r.check_s += took;
  record(r.remaining, true);
  if (r.remaining > 0 && !def_.allow_remaining && r.error.empty())
    r.error = std::to_string(r.remaining) + " contacts remain after the response" +
              (r.message.empty() ? "" : " (" + r.message + ")");
  r.response_s = total.seconds() - r.ccd_s - r.trace_s;
  contacts_ = std::move(all);
}

}  // namespace taut
