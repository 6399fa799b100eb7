#pragma once
// `sdp`: the paper's response (its 4.2). The contacts' rows and determinant LMIs are projected
// together with the strain constraints of every strain-limited mesh, zone by zone, falling back
// through fixed levels where the full problem admits nothing (sdp.cpp, docs/collisions.md).
#include <memory>

#include "engine/collision/response.hpp"

namespace taut {

std::unique_ptr<ContactResponse> make_sdp_response(const CollisionDef& def);

}  // namespace taut
