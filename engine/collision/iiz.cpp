#include "engine/collision/iiz.hpp"

#include "engine/collision/zone_projection.hpp"
#include "engine/projection/contact_problem.hpp"

namespace taut {

namespace {

class IizResponse : public ContactResponse {
 public:
  explicit IizResponse(const CollisionDef& def) : thickness_(def.thickness), zp_(make_zone_projection()) {}
  bool project(const Model& model, const Points&, const Points& target, const std::vector<Contact>& contacts, Points& x,
               CollisionReport& r) override {
    ProjectionProblem p = contact_rows_problem(model, target, contacts);
    int zones = 0;
    Points xs;
    const SolveReport sr = project_local(p, *zp_.solver, zp_.settings, zp_.local, xs, &zones);
    r.zones += zones;
    r.solver_iterations += sr.iterations;
    r.rescued += sr.rescued;
    r.numerics += sr.numerics;
    if (accepted(sr.status) && !rows_met(p, 0, xs, thickness_)) {
      r.message =
          "projection " + std::string(to_string(sr.status)) + ": contact constraints unmet (" + sr.message + ")";
      return false;
    }
    if (sr.status != SolveStatus::Optimal)
      r.message = std::string("projection ") + to_string(sr.status) + ": " + sr.message;
    if (accepted(sr.status)) x = xs;
    return accepted(sr.status);
  }

 private:
  double thickness_;
  ZoneProjection zp_;
};

}  // namespace

std::unique_ptr<ContactResponse> make_iiz_response(const CollisionDef& def) {
  return std::make_unique<IizResponse>(def);
}

}  // namespace taut
