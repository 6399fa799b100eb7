#pragma once
// Shared by the fuzz targets: the input as a file of the process's own (the loaders under test
// read paths, as they do in use).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace taut::fuzz {

// Writes bytes to TMPDIR/taut-fuzz-PID.EXT (rewritten for every input) and returns the path.
inline std::string input_file(const uint8_t* data, size_t size, const std::string& ext) {
  const char* dir = std::getenv("TMPDIR");
  const std::string path =
      std::string(dir && *dir ? dir : "/tmp") + "/taut-fuzz-" + std::to_string(getpid()) + "." + ext;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();  // the harness's own failure, not the code's under test
  if (size) std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}

}  // namespace taut::fuzz
