#pragma once
// Collision handling after integration and strain limiting (DESIGN.md sections 1 and 3, the paper's
// 3.2 and 4.2): detect contacts along the straight paths x0 -> x (and the obstacles' motion), add
// their constraints, re-project, until detection finds nothing; a rigid-impact-zone fail-safe when
// iterations run out; then an independent pass over the whole step counts what remains.
//
// Detection is detect.hpp, the problems are built in projection/contact_problem.hpp, and the
// projection is one of the responses of the registry (engine/registry.hpp): sdp.hpp, iiz.hpp.
#include <memory>
#include <string>
#include <vector>

#include "engine/collision/detect.hpp"
#include "engine/solvers/solver.hpp"
#include "engine/step/model.hpp"

namespace taut {

// One detection pass of a step's collision stage, with collisions.trace (report.json's
// collisions.passes): error against time for the response.
struct CollisionPass {
  double t_s = 0;        // s since the stage began, at the end of this pass's detection
  int contacts = 0;      // contacts it found: what the response so far left
  double violation = 0;  // largest strain-limit violation of the positions it examined
  int flipped = 0;       // their elements turned over (against the start of the step)
  bool check = false;    // the independent final pass (its contacts are `remaining`)
};

// What the collision stage did in one step (report.json "collisions").
struct CollisionReport {
  bool active = false;
  std::string solver;                 // the response: sdp, iiz or iiz+sl
  int detected = 0;                   // contacts found, over all iterations
  int resting = 0;                    // resting pairs projected before the first detection (detect.hpp)
  int iterations = 0;                 // detect/project iterations that found contacts (0: nothing to do)
  int remaining = 0;                  // contacts an independent pass over the whole step finds afterwards
  int zones = 0;                      // impact zones projected, over all iterations
  int whole_projections = 0;          // sdp: whole-problem projections after zones ran out (local.hpp)
  int whole_kept = 0;                 // ... of which the optimal answer was kept
  int whole_first = 0;                // sdp: whole-problem projections instead of zones covering most of it
  int whole_held = 0;                 // sdp: ... made at once, after an earlier call of the step ran out of passes
  bool failsafe = false;              // rigid impact zones were used
  int failsafe_zones = 0;             // rigid zones at the end of the fail-safe
  int solver_iterations = 0;          // projection solver iterations, over all zones and iterations
  int rescued = 0;                    // zone solves SDPA answered after ipm failed numerically
  SolveNumerics numerics;             // trouble the zone solves got past (solvers/solver.hpp)
  int sticking = 0, sliding = 0;      // friction: contact vertices held in place, slowed
  std::vector<int> contact_vertices;  // the simulated vertices of the step's contacts (frames), sorted
  double ccd_s = 0;                   // s: detection (including the final pass): the three below
  int detection_passes = 0;           // detection passes that looked for contacts to respond to ...
  double detection_s = 0;             // ... and their time (the fail-safe's included)
  double check_s = 0;                 // s: the independent final pass
  double resting_s = 0;               // s: finding resting pairs (resting_contacts)
  double response_s = 0;              // s: projection and fail-safe (iiz+sl: and its strain passes)
  // iiz+sl: strain-stage passes run within this collision stage, each followed by detection and
  // iiz again (stage_collide.cpp), and their time (a part of response_s)
  int alternations = 0;
  double strain_s = 0;
  std::vector<CollisionPass> passes;  // with collisions.trace: every detection pass, in order
  double trace_s = 0;                 // s spent measuring strain for `passes` (in no other time)
  std::string error;                  // set when the step cannot go on (the stepper raises it)
  std::string message;                // detail (fail-safe, solver status)
  // set when the strain limits and the contact rows were certified infeasible together (sdp with
  // strain constraints): what conflicts, in words; the step then fails where finer substeps cannot help
  std::string infeasible;
};

// Adds `more`, a later pass over the same step, to `total`: counts and times add up, its detection
// passes follow total's (their times shifted by total's time so far); what the end state says
// (contacts remaining, the error, the message, the infeasibility) is the later pass's where it
// says anything.
void accumulate(CollisionReport& total, const CollisionReport& more);

// A response: how the detected contacts are projected away (one per registry entry).
class ContactResponse {
 public:
  virtual ~ContactResponse() = default;
  // At the start of each step's collision stage: forget what the last step's iterations learnt.
  virtual void start_step() {}
  // At the start of each whole step, before its substeps and their retries (start_step comes at
  // each of those): forget what the last whole step learnt. Checkpoints fall between whole steps,
  // so what a response keeps from one substep to the next needs no saving.
  virtual void start_whole_step() {}
  // Projects `target` (the positions before the response) onto the constraints of `contacts` (all
  // that this step found so far) and returns true with the result in x; false when no projection
  // met every contact row (r.message says why; x is then as the last accepted projection left it).
  virtual bool project(const Model& model, const Points& x0, const Points& target, const std::vector<Contact>& contacts,
                       Points& x, CollisionReport& r) = 0;
  // Whether this whole step's calls project the whole problem, every strain limit with the
  // contacts, before anything else (sdp's hold, sdp.cpp): their answers then replace the strain
  // stage's wherever contacts are found.
  virtual bool projects_whole() const { return false; }
};

// Coulomb friction between cloth vertices and what they touch (Bridson et al. 2002's rule,
// applied to positions): the response pushed vertex v out by dn along its contact normal,
// relative to the point it touches; its friction may take up to mu * dn off its tangential motion
// relative to that point over the step. Motion within that bound is removed (static friction: it
// sticks), longer motion is shortened by it (kinetic friction). Each vertex takes its contact that
// pushed it furthest, so that several pairs never count one push twice. Contacts: plane rows and
// vertices against obstacle faces (the obstacle's coefficient), and vertices against cloth faces
// (collisions.friction), whose correction is shared with the face's corners by their masses, as
// an impulse; edge-edge pairs have none. `before` are the positions before the response; x is
// changed in place.
struct FrictionCounts {
  int sticking = 0, sliding = 0;
};
FrictionCounts apply_friction(const Model& model, const Points& x0, const Points& before,
                              const std::vector<Contact>& contacts, const std::vector<Pose>& p0,
                              const std::vector<Pose>& p1, Points& x);
// Whether any obstacle of the model has friction (else the friction pass is left out).
bool has_friction(const Model& model);

class CollisionHandler {
 public:
  explicit CollisionHandler(const Model& model);
  // x0: positions at the start of the step; x: the end positions so far (after integration and
  // strain limiting), replaced by collision-free ones. Fills r.error when the step cannot go on.
  void handle(const Model& model, const Points& x0, Points& x, const std::vector<Pose>& p0, const std::vector<Pose>& p1,
              CollisionReport& r);
  // The contacts of the last handle() (its response's constraints), for the velocity update.
  const std::vector<Contact>& contacts() const { return contacts_; }
  void start_whole_step() { response_->start_whole_step(); }
  bool projects_whole() const { return response_->projects_whole(); }

 private:
  CollisionDef def_;
  CollisionGeometry geom_;
  std::unique_ptr<ContactResponse> response_;
  bool friction_ = false;
  std::vector<Contact> contacts_;
};

}  // namespace taut
