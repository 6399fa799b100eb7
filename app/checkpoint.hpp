#pragma once
// Checkpoints of `taut run` (--checkpoint-every N, and on SIGINT or SIGTERM): the State of the
// step spine and everything the run's outputs carry (report.json's steps so far, the summary's
// figures, frame and export counts), written atomically to OUT/checkpoints/step_NNNNNNNN.ckpt.
// `taut run --resume` reads the newest and goes on as the uninterrupted run would. The file is
// CBOR: every double keeps its bits.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace taut {

struct RunCheckpoint {
  int step = 0;            // steps completed
  std::string scene_hash;  // of the scene file's bytes
  std::string model_hash;  // of the model's rest positions, dt and element counts
  nlohmann::json options;  // what fixes the outputs' schedule (every, frames, export, ...)
  std::string state;       // save_state's bytes
  nlohmann::json run;      // report steps, summary figures, frame and export counts, resumes
};

// Keeps this many of the newest checkpoints; older ones are removed.
constexpr int kCheckpointsKept = 2;

// DIR/step_NNNNNNNN.ckpt, synced and renamed into place; returns its path. Throws
// std::runtime_error naming the file.
std::filesystem::path write_checkpoint(const std::filesystem::path& dir, const RunCheckpoint& c);
// The newest checkpoint in DIR, if any.
std::optional<std::filesystem::path> latest_checkpoint(const std::filesystem::path& dir);
// Throws std::runtime_error "FILE: why" when it is not a checkpoint of this version.
RunCheckpoint read_checkpoint(const std::filesystem::path& file);

// FNV-1a of a file's bytes, as 16 hex digits; "" when it cannot be read.
std::string file_hash(const std::string& path);
std::string bytes_hash(const std::string& bytes);

}  // namespace taut
