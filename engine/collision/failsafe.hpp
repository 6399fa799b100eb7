#pragma once
// The fail-safe when the response cannot clear every contact (Provot 1997, Bridson et al. 2002):
// rigid impact zones.
#include <vector>

#include "engine/collision/detect.hpp"
#include "engine/collision/response.hpp"

namespace taut {

// The points of touching pairs, merged through shared points, move as one rigid body with the
// zone's momentum; a zone that touches an obstacle moves with it. Zones grow by what detection
// (with `det`) finds after each pass. Returns whether a pass found nothing left.
bool rigid_impact_zones(const Model& model, const CollisionGeometry& geom, const DetectOptions& det, const Points& x0,
                        Points& x, const std::vector<Pose>& p0, const std::vector<Pose>& p1,
                        const std::vector<Contact>& contacts, CollisionReport& r);

}  // namespace taut
