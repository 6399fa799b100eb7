#include "engine/collision/sdp.hpp"

#include <iterator>
#include <limits>
#include <optional>
#include <utility>

#include "engine/collision/zone_projection.hpp"
#include "engine/projection/contact_problem.hpp"

namespace taut {

namespace {

// The sdp projection's levels, tried in order within a step (see project_sdp).
enum class StrainSet { None, NoFlip, Full };
struct SdpLevel {
  StrainSet strain;
  bool det;
  const char* note;
};
constexpr SdpLevel kLevels[] = {{StrainSet::Full, true, ""},
                                {StrainSet::Full, false, "determinant constraints dropped"},
                                {StrainSet::NoFlip, true, "strain limits relaxed to no inversion"},
                                {StrainSet::None, true, "strain constraints left to the strain stage"},
                                {StrainSet::None, false, "strain and determinant constraints dropped"}};
constexpr int kNumLevels = int(std::size(kLevels));
// where a response without strain constraints starts
constexpr int kFirstLevelWithoutStrain = 3;
static_assert(kLevels[kFirstLevelWithoutStrain].strain == StrainSet::None &&
              kLevels[kFirstLevelWithoutStrain - 1].strain != StrainSet::None);
// the no-inversion level's lower limit, as a fraction of the element's own
constexpr double kNoFlipFraction = 0.1;

// In words: what the certified-infeasible projection of the limits and the contacts involved.
std::string why_infeasible(const Model& model, const std::vector<Contact>& contacts, const SolveReport& sr) {
  std::vector<char> obstacle(model.obstacles.size(), 0), mesh(model.meshes.size(), 0);
  auto mesh_of = [&](int v) {
    for (size_t m = 0; m < model.meshes.size(); ++m)
      if (v >= model.meshes[m].first_vertex && v < model.meshes[m].first_vertex + model.meshes[m].num_vertices)
        return int(m);
    return -1;
  };
  int with_obstacles = 0;
  for (const Contact& c : contacts) {
    if (c.obstacle >= 0) obstacle[size_t(c.obstacle)] = 1, ++with_obstacles;
    for (const ContactPoint& q : c.p)
      if (const int m = q.vertex >= 0 ? mesh_of(q.vertex) : -1; m >= 0) mesh[size_t(m)] = 1;
  }
  auto names = [](const std::vector<std::string>& v) {
    std::string out;
    for (size_t i = 0; i < v.size(); ++i) out += (i ? ", '" : "'") + v[i] + "'";
    return out;
  };
  std::vector<std::string> meshes, obstacles, pins;
  for (size_t m = 0; m < mesh.size(); ++m)
    if (mesh[m]) meshes.push_back(model.meshes[m].name);
  for (size_t o = 0; o < obstacle.size(); ++o)
    if (obstacle[o]) obstacles.push_back(model.obstacles[o].name);
  for (const PinGroup& g : model.pins) {
    const int m = g.vertices.empty() ? -1 : mesh_of(g.vertices[0]);  // a group lies in one mesh
    if (m >= 0 && mesh[size_t(m)]) pins.push_back(g.name);
  }
  const bool one = meshes.size() == 1;
  std::string msg = (one ? "mesh " : "meshes ") + names(meshes) + ": " + (one ? "its" : "their") +
                    " strain limits and the " + std::to_string(contacts.size()) +
                    " contact rows of this step admit no configuration";
  if (!obstacles.empty())
    msg += ": obstacle(s) " + names(obstacles) + " (infinite mass: they do not give way) press on it in " +
           std::to_string(with_obstacles) + " of them" +
           (pins.empty() ? "" : " while pins " + names(pins) + " hold it");
  return msg + "; the projection's convex problem is certified infeasible (" + sr.message + ")";
}

class SdpResponse : public ContactResponse {
 public:
  explicit SdpResponse(const CollisionDef& def)
      : thickness_(def.thickness),
        first_level_(def.with_strain ? 0 : kFirstLevelWithoutStrain),
        zp_(make_zone_projection()) {
    // a zone that still breaks the limits after its passes gets the whole problem's projection
    // before the step settles for broken limits (and, in taut run, retries in finer substeps)
    zp_.local.whole_when_exhausted = true;
    // Zones that cover more than half of the elements from the first pass on are the whole
    // problem in all but name, and their passes only grow towards it: project the whole problem
    // at once (measured: the funnel's first 40 steps 5,593 -> 3,631 ipm iterations; issue 17's
    // 48 x 48 sheet at 30 m/s 29.5 -> 22.1 s of collision handling; ball_three_layers, where no
    // first pass covers half, unchanged). The rule on the zones' work is left off: it also went
    // whole where zones would have settled (ball_three_layers' collision stage 12% slower).
    zp_.local.auto_global = true;
    zp_.local.global_work = std::numeric_limits<double>::infinity();
  }
  void start_step() override {
    level_ = first_level_;
    zones_level_ = -1;  // no zones carried over from the last step (project clears them)
  }
  void start_whole_step() override { whole_at_once_ = false; }
  bool project(const Model& model, const Points& x0, const Points& target, const std::vector<Contact>& contacts,
               Points& x, CollisionReport& r) override;
  bool projects_whole() const override { return whole_at_once_; }

 private:
  double thickness_;
  int first_level_;
  ZoneProjection zp_;
  int level_ = 0;  // how much of the projection this step's iterations keep (see project)
  // the zones of this step's last projection, and the level they were solved at
  std::vector<char> zones_;
  int zones_level_ = -1;
  // Once a call of this whole step ran out of zone passes and kept the whole problem's answer, the
  // step's later calls (its later detection iterations, substeps and retries) project the whole
  // problem first: their zones would grow the same way. On issue 17's 48 x 48 sheet struck at
  // 30 m/s, every first detection iteration of a substep grew its zones through four passes
  // (about 130, 500, 1,700 and 3,800 of 4,608 elements, 0.39 s) before the whole projection (0.31
  // s) it ended with. ball_three_layers' zones never run out of passes, so it does not change.
  bool whole_at_once_ = false;
};

bool SdpResponse::project(const Model& model, const Points& x0, const Points& target,
                          const std::vector<Contact>& contacts, Points& x, CollisionReport& r) {
  const int n = model.num_vertices();
  ContactProblem cp = strain_and_contacts_problem(model, x0, target, contacts);
  ProjectionProblem& p = cp.problem;
  const size_t first_det = cp.first_det, first_contact = cp.first_contact;
  // The determinant LMIs are Kovalsky-style convex subsets with the start's frames: for a flat
  // pair (a vertex close to its face) they bound how far the vertex may move in any direction,
  // and with the rows and the strain LMIs they can leave nothing (pairs that turn or slide far
  // in one step, a layer pressed between a ball and another layer). The rows alone separate every
  // detected pair, so the projection falls back: without the determinants; then with the strain
  // limits relaxed to "no element turns over" (each element's lower LMI alone, at a tenth of its
  // lower limit), with the determinants; then without strain constraints; then with the rows
  // alone. Strain goes last: the next step's strain stage must restore the limits from a start
  // that breaks them, and its frames from such a start may admit nothing. A level that failed
  // (infeasible, a numerical failure, or contact rows still unmet when its passes ran out) is not
  // tried again in the step.
  Points xs;
  SolveReport sr;
  const std::vector<ProjElement> all_elements = p.elements;
  const bool has_strain = first_det > 0, has_det = all_elements.size() > first_det;
  std::optional<std::pair<StrainSet, bool>> tried;  // the element set of the last attempt
  bool ok = false;
  for (; level_ < kNumLevels; ++level_) {
    const SdpLevel& lv = kLevels[level_];
    const StrainSet strain = has_strain ? lv.strain : StrainSet::None;
    const bool det = lv.det && has_det;
    if (tried == std::make_pair(strain, det)) continue;  // the same problem as the level before
    tried = std::make_pair(strain, det);
    p.elements.clear();
    if (strain == StrainSet::Full)
      p.elements.insert(p.elements.end(), all_elements.begin(), all_elements.begin() + long(first_det));
    if (strain == StrainSet::NoFlip)
      for (size_t k = 0; k < first_det; ++k) {
        ProjElement e = all_elements[k];
        e.upper = false;
        e.s_min *= kNoFlipFraction;  // s_min > 0 (validated), so det F > 0 is kept
        p.elements.push_back(e);
      }
    if (det) p.elements.insert(p.elements.end(), all_elements.begin() + long(first_det), all_elements.end());
    // A later detection iteration adds a few contacts to the same problem: its zones start at the
    // size the last iteration grew them to (project_local's zone_memory). The full 80-step
    // ball_three_layers run: 25% fewer ipm iterations, the same detection iterations per step.
    if (zones_level_ != level_) zones_.clear();
    zones_level_ = level_;
    int zones = 0;
    LocalOutcome oc;
    zp_.local.whole_at_once = whole_at_once_ && level_ == 0;
    sr = project_local(p, *zp_.solver, zp_.settings, zp_.local, xs, &zones, &zones_, &oc);
    if (oc.whole_kept && level_ == 0) whole_at_once_ = true;
    r.whole_held += oc.whole_at_once ? 1 : 0;
    r.zones += zones;
    r.whole_projections += oc.whole_finish ? 1 : 0;
    r.whole_first += oc.went_global ? 1 : 0;
    r.whole_kept += oc.whole_kept ? 1 : 0;
    r.solver_iterations += sr.iterations;
    r.rescued += sr.rescued;
    r.numerics += sr.numerics;
    ok = accepted(sr.status) && rows_met(p, first_contact, xs, thickness_);
    // Without the determinants (a conservative subset) nothing but the limits and the contact rows
    // is left: a certificate here, where it is proven (one against the upper limits and the rows
    // alone, since the lower LMIs are frame-built: solver.cpp, project()), says they cannot all
    // hold, whatever the later levels find.
    if (strain == StrainSet::Full && !det && sr.status == SolveStatus::Infeasible && sr.proven && r.infeasible.empty())
      r.infeasible = why_infeasible(model, contacts, sr);
    if (ok) {
      if (level_ > 0) r.message = std::string(lv.note) + " from iteration " + std::to_string(r.iterations);
      break;
    }
  }
  if (!ok) {
    r.message = "projection " + std::string(to_string(sr.status)) + ": " +
                (accepted(sr.status) ? "contact constraints unmet (" + sr.message + ")" : sr.message);
    return false;
  }
  x = xs.topRows(n);
  return true;
}

}  // namespace

std::unique_ptr<ContactResponse> make_sdp_response(const CollisionDef& def) {
  return std::make_unique<SdpResponse>(def);
}

}  // namespace taut
