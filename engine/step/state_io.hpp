#pragma once
// A State as bytes and back, exactly (checkpoints, `taut run --resume`): every double keeps its
// bits, so a run restored from them goes on as the uninterrupted run would.
#include <stdexcept>
#include <string>

#include "engine/step/model.hpp"
#include "engine/step/state.hpp"

namespace taut {

// Not a State of this model, or not a State at all (truncated, another format version).
struct StateFormatError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string save_state(const State& state);
// Throws StateFormatError when the bytes are not a State of `model` (its vertex, element,
// obstacle and pin counts).
State load_state(const std::string& bytes, const Model& model);

}  // namespace taut
