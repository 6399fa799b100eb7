// Fuzz target: the CCD query reader (shared/data/ccd-queries' CSV format) and the CCD on whatever
// coordinates it reads; the first byte picks vertex-face or edge-edge. Every input ends in a count
// or a std::runtime_error naming the file and line.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "app/ccd_queries.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string path = taut::fuzz::input_file(data + 1, size - 1, "csv");
  try {
    (void)taut::check_query_file(path, data[0] & 1);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
