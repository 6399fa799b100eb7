#include "engine/step/verdict.hpp"

#include <algorithm>

#include "engine/step/format.hpp"

namespace taut {

namespace {

bool enforced(const MaterialDef& m) { return m.strain_limits && m.limiting.enabled; }

// Each element's breach, if any, with its index within its own mesh.
template <class Element>
void collect(const Model& model, const std::vector<Element>& elements, const std::vector<ElementStrain>& strain,
             bool triangles, StepVerdict& v, std::vector<ElementBreach>& out) {
  std::vector<int> first(model.meshes.size(), -1);
  for (size_t e = 0; e < elements.size() && e < strain.size(); ++e) {
    const Element& el = elements[e];
    if (first[el.mesh] < 0) first[el.mesh] = int(e);
    const MaterialDef& mat = model.materials[el.material];
    if (!enforced(mat)) continue;
    const ElementStrain& s = strain[e];
    const double violation = limit_violation(mat, s);
    v.max_violation = std::max(v.max_violation, violation);
    v.flipped += s.flipped;
    if (violation > kStrainHeld || s.flipped)
      out.push_back({model.meshes[el.mesh].name, triangles, int(e) - first[el.mesh], s.sigma_min, s.sigma_max,
                     violation, s.flipped});
  }
}

// what a projection whose frames came from the relaxation did (solver.cpp, project())
constexpr const char* relaxed_note =
    " projection(s) took their frames from a solution of the upper limits, pins and rows alone (no other frames "
    "admitted the lower limits)";

}  // namespace

StepVerdict check_strain(const Model& model, const std::vector<ElementStrain>& tris,
                         const std::vector<ElementStrain>& tets) {
  StepVerdict v;
  std::vector<ElementBreach> breaches;
  collect(model, model.tris, tris, true, v, breaches);
  collect(model, model.tets, tets, false, v, breaches);
  v.strain = v.max_violation <= kStrainHeld;
  v.inversion = v.flipped == 0;
  // the worst elements by violation, then the first turned over ones, kWorstElements of each
  std::stable_sort(breaches.begin(), breaches.end(),
                   [](const ElementBreach& a, const ElementBreach& b) { return a.violation > b.violation; });
  int violated = 0, flipped = 0;
  for (const ElementBreach& b : breaches) {
    const bool by_violation = b.violation > kStrainHeld && violated < kWorstElements;
    const bool by_flip = b.flipped && flipped < kWorstElements;
    if (!by_violation && !by_flip) continue;
    violated += by_violation;
    flipped += by_flip;
    v.worst.push_back(b);
  }
  return v;
}

StepVerdict check_step(const Model& model, const State& state, const StepReport& r) {
  StepVerdict v = check_strain(model, state.tri_strain, state.tet_strain);
  if (r.collisions.active) {
    v.remaining = r.collisions.remaining;
    v.contacts = v.remaining == 0;
    v.collisions_fell_back = !r.collisions.message.empty();
    if (v.collisions_fell_back) v.used.push_back("collisions: " + r.collisions.message);
    if (r.collisions.rescued > 0)
      v.used.push_back("collisions: " + std::to_string(r.collisions.rescued) + " zone solve(s) rescued by sdpa");
    if (r.collisions.numerics.relaxed_frames > 0)
      v.used.push_back("collisions: " + std::to_string(r.collisions.numerics.relaxed_frames) + relaxed_note);
  }
  if (r.limiting.rescued > 0)
    v.used.push_back("strain: " + std::to_string(r.limiting.rescued) + " solve(s) rescued by sdpa");
  if (r.limiting.numerics.relaxed_frames > 0)
    v.used.push_back("strain: " + std::to_string(r.limiting.numerics.relaxed_frames) + relaxed_note);
  return v;
}

std::string StepVerdict::broken() const {
  std::string out;
  auto add = [&](const std::string& s) { out += (out.empty() ? "" : "; ") + s; };
  auto first = [&](bool want_flipped) -> std::string {
    for (const ElementBreach& b : worst)
      if (want_flipped ? b.flipped : b.violation > kStrainHeld)
        return " (mesh '" + b.mesh + "' " + (b.triangle ? "triangle " : "tetrahedron ") + std::to_string(b.element) +
               ", sigma " + format_g(b.sigma_min, 7) + ".." + format_g(b.sigma_max, 7) + ")";
    return "";
  };
  if (!contacts) add("contacts: " + std::to_string(remaining) + " left after the response");
  if (!inversion) add("inversion: " + std::to_string(flipped) + " element(s) turned over" + first(true));
  if (!strain) add("strain limits: max violation " + format_g(max_violation) + first(false));
  return out;
}

std::string StepVerdict::stage() const { return !contacts || collisions_fell_back ? "collide" : "strain"; }

}  // namespace taut
