#include "app/checkpoint.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <vector>

#include "app/util.hpp"

namespace fs = std::filesystem;

namespace taut {

namespace {

constexpr const char* kFormat = "taut-checkpoint";
constexpr int kVersion = 1;
const std::regex kName(R"(step_(\d{8,})\.ckpt)");

// (step, path) of every checkpoint in dir, oldest first.
std::vector<std::pair<long, fs::path>> checkpoints(const fs::path& dir) {
  std::vector<std::pair<long, fs::path>> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (e.is_regular_file(ec) && std::regex_match(name, m, kName)) out.emplace_back(std::stol(m[1]), e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

std::string bytes_hash(const std::string& bytes) {
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string file_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  std::ostringstream s;
  s << in.rdbuf();
  return bytes_hash(s.str());
}

fs::path write_checkpoint(const fs::path& dir, const RunCheckpoint& c) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir.string() + ": cannot create the checkpoint folder: " + ec.message());
  const nlohmann::json j = {
      {"format", kFormat},
      {"version", kVersion},
      {"step", c.step},
      {"scene_hash", c.scene_hash},
      {"model_hash", c.model_hash},
      {"options", c.options},
      {"state", nlohmann::json::binary(std::vector<std::uint8_t>(c.state.begin(), c.state.end()))},
      {"run", c.run}};
  const std::vector<std::uint8_t> bytes = nlohmann::json::to_cbor(j);
  char name[32];
  std::snprintf(name, sizeof name, "step_%08d.ckpt", c.step);
  const fs::path file = dir / name;
  write_file_atomically(file.string(), std::string(bytes.begin(), bytes.end()), true);
  auto all = checkpoints(dir);
  for (size_t i = 0; i + kCheckpointsKept < all.size(); ++i) fs::remove(all[i].second, ec);
  return file;
}

std::optional<fs::path> latest_checkpoint(const fs::path& dir) {
  const auto all = checkpoints(dir);
  if (all.empty()) return std::nullopt;
  return all.back().second;
}

RunCheckpoint read_checkpoint(const fs::path& file) {
  const std::string where = file.string() + ": ";
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(where + "cannot read");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  nlohmann::json j;
  try {
    j = nlohmann::json::from_cbor(bytes);
  } catch (const nlohmann::json::exception&) {
    throw std::runtime_error(where + "not a taut checkpoint (unreadable; truncated?)");
  }
  if (!j.is_object() || j.value("format", "") != kFormat) throw std::runtime_error(where + "not a taut checkpoint");
  if (j.value("version", 0) != kVersion)
    throw std::runtime_error(where + "a checkpoint of another version of taut (format " +
                             std::to_string(j.value("version", 0)) + ", this one reads " + std::to_string(kVersion) +
                             ")");
  try {
    RunCheckpoint c;
    c.step = j.at("step").get<int>();
    c.scene_hash = j.at("scene_hash").get<std::string>();
    c.model_hash = j.at("model_hash").get<std::string>();
    c.options = j.at("options");
    const auto& state = j.at("state").get_binary();
    c.state.assign(state.begin(), state.end());
    c.run = j.at("run");
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + "an incomplete checkpoint (" + e.what() + ")");
  }
}

}  // namespace taut
