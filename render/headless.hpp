#pragma once
// An OpenGL 3.3 core context without a display or window, through EGL (Mesa's surfaceless
// platform, or an EGL device on GPU machines). Rendering goes into framebuffer objects.
#include <memory>
#include <stdexcept>
#include <string>

namespace taut {

struct RenderError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class HeadlessContext {
 public:
  // Throws RenderError saying which EGL call failed.
  static std::unique_ptr<HeadlessContext> create();
  ~HeadlessContext();
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;

  const std::string& description() const { return description_; }  // GL renderer and version

 private:
  HeadlessContext() = default;
  void* display_ = nullptr;
  void* context_ = nullptr;
  std::string description_;
};

}  // namespace taut
