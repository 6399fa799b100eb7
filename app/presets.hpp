#pragma once
// `taut presets`: the measured fabrics a material may start from (engine/step/fabrics.hpp), with
// the linear cloth fitted to each and how well it fits.

namespace taut {

// Prints a Markdown table (or, with `json`, a JSON array) on stdout; returns the exit status.
int presets_command(bool json);

}  // namespace taut
