#pragma once
// Lines of the keys in a scene script's returned table constructor, found by a small Lua
// tokenizer, so that a validation error can name the line of the offending key.
// Paths look like `meshes[1].grid.resolution`. Tables built elsewhere in the script (in locals,
// by functions) are not mapped; their errors name the line of the nearest mapped ancestor.
#include <map>
#include <string>

namespace taut {

class SourceMap {
 public:
  explicit SourceMap(const std::string& source);
  // Line of `path`, or of its nearest mapped ancestor, or of the `return`, or 1.
  int line(const std::string& path) const;

 private:
  std::map<std::string, int> lines_;
  int return_line_ = 1;
};

}  // namespace taut
