// Fuzz target: the mesh importer (assimp behind it) and the cloth mesh checks on arbitrary bytes;
// the first byte picks the format by extension. Every input ends in a mesh or a MeshImportError.
#include <cstdint>
#include <string>

#include "engine/mesh/import.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const char* kExt[] = {"obj", "ply", "stl", "off"};
  const std::string path = taut::fuzz::input_file(data + 1, size - 1, kExt[data[0] % 4]);
  try {
    const taut::TriMesh m = taut::import_mesh(path);
    taut::check_cloth_mesh(m, "fuzz");
  } catch (const taut::MeshImportError&) {
  }
  return 0;
}
