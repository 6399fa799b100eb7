#pragma once
// `iiz`: Harmon et al. 2008's inelastic impact zones, the baseline response: each zone (the pairs'
// points, merged through shared points) is projected onto its pairs' linear rows, nothing else, so
// strain limits and element orientation are left to the next step.
#include <memory>

#include "engine/collision/response.hpp"

namespace taut {

std::unique_ptr<ContactResponse> make_iiz_response(const CollisionDef& def);

}  // namespace taut
