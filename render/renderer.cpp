#include "render/renderer.hpp"

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>
#include <imgui.h>

#include <imgui_impl_opengl3.h>
#include <cfloat>
#include <deque>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace taut {

namespace {

using Vec3f = Eigen::Vector3f;
using Mat4f = Eigen::Matrix4f;

const char* kMeshVS = R"(#version 330 core
layout(location = 0) in vec3 pos;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec3 colour;
uniform mat4 view_proj;
out vec3 v_normal;
out vec3 v_colour;
out vec3 v_pos;
void main() {
  v_normal = normal;
  v_colour = colour;
  v_pos = pos;
  gl_Position = view_proj * vec4(pos, 1.0);
})";

const char* kMeshFS = R"(#version 330 core
in vec3 v_normal;
in vec3 v_colour;
in vec3 v_pos;
uniform vec3 eye;
uniform vec3 light_dir;
uniform int flat_colour;
out vec4 frag;
void main() {
  if (flat_colour == 1) { frag = vec4(v_colour, 1.0); return; }
  vec3 n = normalize(v_normal);
  vec3 to_eye = normalize(eye - v_pos);
  if (dot(n, to_eye) < 0.0) n = -n;  // two-sided: light the side we see
  float key = max(dot(n, light_dir), 0.0);
  float sky = 0.5 + 0.5 * n.y;  // hemisphere fill: folds facing down are darker
  vec3 h = normalize(light_dir + to_eye);
  float spec = pow(max(dot(n, h), 0.0), 40.0) * 0.10;
  vec3 c = v_colour * (0.22 + 0.63 * key + 0.15 * sky) + vec3(spec);
  frag = vec4(min(c, vec3(1.0)), 1.0);
})";

const char* kGroundVS = R"(#version 330 core
layout(location = 0) in vec3 pos;
uniform mat4 view_proj;
out vec3 v_pos;
void main() { v_pos = pos; gl_Position = view_proj * vec4(pos, 1.0); })";

const char* kGroundFS = R"(#version 330 core
in vec3 v_pos;
uniform vec3 eye;
uniform float spacing;
uniform float extent;
out vec4 frag;
void main() {
  vec2 g = v_pos.xz / spacing;
  vec2 w = fwidth(g);
  vec2 d = abs(fract(g - 0.5) - 0.5) / max(w, vec2(1e-4));
  float line = 1.0 - min(min(d.x, d.y), 1.0);
  float fade = clamp(1.0 - length(v_pos.xz - eye.xz) / (extent * 1.2), 0.0, 1.0);
  vec3 base = vec3(0.80, 0.81, 0.83);
  vec3 c = mix(base, vec3(0.55, 0.56, 0.60), line * fade);
  frag = vec4(c, 1.0);
})";

GLuint compile(GLenum type, const char* src) {
  GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw RenderError(std::string("shader compilation failed: ") + log);
  }
  return s;
}

GLuint program(const char* vs, const char* fs) {
  GLuint p = glCreateProgram();
  GLuint a = compile(GL_VERTEX_SHADER, vs), b = compile(GL_FRAGMENT_SHADER, fs);
  glAttachShader(p, a);
  glAttachShader(p, b);
  glLinkProgram(p);
  glDeleteShader(a);
  glDeleteShader(b);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw RenderError(std::string("shader link failed: ") + log);
  }
  return p;
}

Mat4f look_at(const Vec3f& eye, const Vec3f& target, const Vec3f& up) {
  const Vec3f f = (target - eye).normalized();
  Vec3f s = f.cross(up);
  if (s.norm() < 1e-6f) {  // up along the view: use the axis least parallel to it
    Eigen::Index axis;
    f.cwiseAbs().minCoeff(&axis);
    s = f.cross(Vec3f::Unit(axis));
  }
  s.normalize();
  const Vec3f u = s.cross(f);
  Mat4f m = Mat4f::Identity();
  m.row(0) << s.transpose(), -s.dot(eye);
  m.row(1) << u.transpose(), -u.dot(eye);
  m.row(2) << -f.transpose(), f.dot(eye);
  return m;
}

Mat4f perspective(float fov_deg, float aspect, float znear, float zfar) {
  const float t = 1.0f / std::tan(fov_deg * float(M_PI) / 360.0f);
  Mat4f m = Mat4f::Zero();
  m(0, 0) = t / aspect;
  m(1, 1) = t;
  m(2, 2) = (zfar + znear) / (znear - zfar);
  m(2, 3) = 2 * zfar * znear / (znear - zfar);
  m(3, 2) = -1;
  return m;
}

Vec3f to_vec(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }

}  // namespace

std::array<float, 3> scalar_colour(float s, const FrameSpec& spec) {
  if (!spec.sequential) return heatmap_colour(s, spec.strain_lo, spec.strain_hi);
  // white at lo to red at hi: the red half of the diverging map
  const float span = spec.strain_hi - spec.strain_lo;
  const float t = span > 0 ? (s - spec.strain_lo) / span : 0.0f;
  return heatmap_colour(1.0f + std::clamp(t, 0.0f, 1.0f), 0.5f, 2.0f);
}

std::array<float, 3> heatmap_colour(float s, float lo, float hi) {
  // diverging: blue (compressed) - white (rest) - red (stretched), saturated at the range ends
  const std::array<float, 3> white{0.97f, 0.97f, 0.97f}, blue{0.13f, 0.32f, 0.85f}, red{0.86f, 0.12f, 0.10f};
  float t;
  const std::array<float, 3>* end;
  if (!std::isfinite(s)) return {0.f, 0.f, 0.f};
  if (s >= 1.0f) {
    t = hi > 1.0f ? (s - 1.0f) / (hi - 1.0f) : 1.0f;
    end = &red;
  } else {
    t = lo < 1.0f ? (1.0f - s) / (1.0f - lo) : 1.0f;
    end = &blue;
  }
  t = std::clamp(t, 0.0f, 1.0f);
  std::array<float, 3> c;
  for (int i = 0; i < 3; ++i) c[i] = white[i] + t * ((*end)[i] - white[i]);
  return c;
}

struct Renderer::Impl {
  GLuint mesh_prog = 0, ground_prog = 0;
  GLuint vao = 0, vbo = 0, ground_vao = 0, ground_vbo = 0;
  GLuint msaa_fbo = 0, msaa_colour = 0, msaa_depth = 0, fbo = 0, colour = 0;
  int w = 0, h = 0;
  ImGuiContext* imgui = nullptr;
  std::vector<float> buffer;
  // mouse state for coming ImGui frames, one per frame (ImGui 1.86 has no input event queue)
  struct MouseFrame {
    ImVec2 pos;
    bool down;
  };
  std::deque<MouseFrame> mouse;
  std::vector<ControlRect> rects;

  void resize(int width, int height) {
    if (width == w && height == h) return;
    if (fbo) {
      glDeleteFramebuffers(1, &fbo);
      glDeleteFramebuffers(1, &msaa_fbo);
      glDeleteRenderbuffers(1, &colour);
      glDeleteRenderbuffers(1, &msaa_colour);
      glDeleteRenderbuffers(1, &msaa_depth);
    }
    w = width;
    h = height;
    const int samples = 4;
    glGenRenderbuffers(1, &msaa_colour);
    glBindRenderbuffer(GL_RENDERBUFFER, msaa_colour);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, w, h);
    glGenRenderbuffers(1, &msaa_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, msaa_depth);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, w, h);
    glGenFramebuffers(1, &msaa_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, msaa_colour);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, msaa_depth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw RenderError("multisampled framebuffer incomplete");
    glGenRenderbuffers(1, &colour);
    glBindRenderbuffer(GL_RENDERBUFFER, colour);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw RenderError("framebuffer incomplete");
  }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.mesh_prog = program(kMeshVS, kMeshFS);
  r.ground_prog = program(kGroundVS, kGroundFS);
  glGenVertexArrays(1, &r.vao);
  glGenBuffers(1, &r.vbo);
  glBindVertexArray(r.vao);
  glBindBuffer(GL_ARRAY_BUFFER, r.vbo);
  for (int a = 0; a < 3; ++a) {
    glEnableVertexAttribArray(a);
    glVertexAttribPointer(a, 3, GL_FLOAT, GL_FALSE, 9 * sizeof(float), reinterpret_cast<void*>(a * 3 * sizeof(float)));
  }
  glGenVertexArrays(1, &r.ground_vao);
  glGenBuffers(1, &r.ground_vbo);
  glBindVertexArray(r.ground_vao);
  glBindBuffer(GL_ARRAY_BUFFER, r.ground_vbo);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
  glBindVertexArray(0);

  IMGUI_CHECKVERSION();
  r.imgui = ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;
  io.LogFilename = nullptr;
  // a scalable font when the system has one (fonts-dejavu-core), else ImGui's built-in bitmap font
  const char* font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  if (std::filesystem::exists(font)) {
    io.Fonts->AddFontFromFileTTF(font, 15.0f);
  } else {
    io.Fonts->AddFontDefault();
  }
  ImGui::StyleColorsDark();  // render() sets the style for each frame's size
  if (!ImGui_ImplOpenGL3_Init("#version 330 core")) throw RenderError("ImGui OpenGL 3 backend failed to start");
}

Renderer::~Renderer() {
  Impl& r = *impl_;
  ImGui::SetCurrentContext(r.imgui);
  ImGui_ImplOpenGL3_Shutdown();
  ImGui::DestroyContext(r.imgui);
  glDeleteProgram(r.mesh_prog);
  glDeleteProgram(r.ground_prog);
  glDeleteBuffers(1, &r.vbo);
  glDeleteBuffers(1, &r.ground_vbo);
  glDeleteVertexArrays(1, &r.vao);
  glDeleteVertexArrays(1, &r.ground_vao);
  if (r.fbo) {
    glDeleteFramebuffers(1, &r.fbo);
    glDeleteFramebuffers(1, &r.msaa_fbo);
    glDeleteRenderbuffers(1, &r.colour);
    glDeleteRenderbuffers(1, &r.msaa_colour);
    glDeleteRenderbuffers(1, &r.msaa_depth);
  }
}

namespace {

void record(std::vector<ControlRect>& rects, const char* label) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  rects.push_back({label, a.x, a.y, b.x, b.y});
}

void draw_panel(OverlayPanel& p, const FrameSpec& spec, std::vector<ControlRect>& rects) {
  rects.clear();
  ImGui::SetNextWindowPos(ImVec2(12, float(spec.height) - 12), 0, ImVec2(0, 1));
  ImGui::SetNextWindowBgAlpha(0.72f);
  ImGui::Begin("##controls", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav | ImGuiWindowFlags_NoMove);
  ImGui::Checkbox("Pause", &p.paused);
  record(rects, "Pause");
  ImGui::SameLine();
  if (ImGui::Button("Step")) ++p.step_presses;
  record(rects, "Step");
  ImGui::Checkbox("Wireframe", &p.wireframe);
  record(rects, "Wireframe");
  ImGui::SameLine();
  ImGui::Checkbox("Ground", &p.ground);
  record(rects, "Ground");
  for (size_t i = 0; i < p.solvers.size(); ++i) {
    if (i > 0) ImGui::SameLine();
    ImGui::RadioButton(p.solvers[i].c_str(), &p.solver, int(i));
    record(rects, p.solvers[i].c_str());
  }
  ImGui::End();
}

// The overlay's size follows the frame's: 1 at 720 rows (the default 1280 x 720), never below
// kMinUiScale (the font's smallest readable size, 15 px * 0.6 = 9 px) nor above kMaxUiScale.
constexpr float kMinUiScale = 0.6f, kMaxUiScale = 2.0f;
float ui_scale(const FrameSpec& spec) { return std::clamp(float(spec.height) / 720.0f, kMinUiScale, kMaxUiScale); }

// A tick label that says the value exactly, to 6 digits: 1.025, not 1.02.
std::string tick_label(float v) {
  char label[32];
  std::snprintf(label, sizeof label, "%.6g", double(v));
  return label;
}

void draw_overlay(const Overlay& o, const FrameSpec& spec) {
  const float u = ui_scale(spec);  // render() set the font scale and style for it
  const float margin = 12 * u;
  ImGui::SetNextWindowPos(ImVec2(margin, margin));
  ImGui::SetNextWindowBgAlpha(0.72f);
  ImGui::Begin("##stats", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoInputs |
                   ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav);
  ImGui::TextUnformatted(o.title.c_str());
  ImGui::Separator();
  float label_w = 0;
  for (const auto& [k, v] : o.rows) label_w = std::max(label_w, ImGui::CalcTextSize(k.c_str()).x);
  for (const auto& [k, v] : o.rows) {
    ImGui::TextUnformatted(k.c_str());
    ImGui::SameLine(label_w + 20 * u);
    ImGui::TextUnformatted(v.c_str());
  }
  if (!o.plot.empty()) {
    ImGui::Separator();
    ImGui::TextUnformatted(o.plot_label.c_str());
    float lo = o.plot[0], hi = o.plot[0];
    for (float v : o.plot) lo = std::min(lo, v), hi = std::max(hi, v);
    ImGui::PlotLines("##solve", o.plot.data(), int(o.plot.size()), 0, nullptr, lo - 0.5f, hi + 0.5f,
                     ImVec2(220 * u, 56 * u));
  }
  ImGui::End();

  if (!o.colour_bar) return;
  // The colour bar and its legend, in one panel at the right: the range with exact ticks, then a
  // swatch per colour the range does not show (beyond hi and below lo, where the colours
  // saturate, and flipped triangles).
  ImDrawList* dl = ImGui::GetForegroundDrawList();
  const float line = ImGui::GetTextLineHeight(), bar_w = 14 * u, pad = 8 * u;
  const float lo = spec.strain_lo, hi = spec.strain_hi;
  const float mid = spec.sequential ? 0.5f * (lo + hi) : 1.0f;
  const float ticks[] = {hi, 0.5f * (hi + mid), mid, 0.5f * (lo + mid), lo};
  float tick_w = ImGui::CalcTextSize("flipped").x;
  for (float t : ticks) tick_w = std::max(tick_w, ImGui::CalcTextSize(("> " + tick_label(t)).c_str()).x);
  const float x1 = float(spec.width) - margin - pad, x0 = x1 - bar_w;
  const float panel_x0 = x0 - pad - tick_w - 6 * u;
  const float y0 = margin + pad + line * 1.4f;
  // the bar takes half the frame's height at most, so that the legend below it stays in the frame
  const float bar_h = std::max(4 * line, std::min(0.5f * float(spec.height), float(spec.height) - y0 - 5 * line));
  const float y1 = y0 + bar_h;
  const float legend_y = y1 + line * 0.6f;
  const float panel_y1 = legend_y + 3 * line * 1.15f + pad * 0.5f;
  dl->AddRectFilled(ImVec2(panel_x0, margin), ImVec2(x1 + pad, panel_y1), IM_COL32(20, 22, 26, 170), 4.0f * u);
  auto col = [&](float s) {
    const auto c = scalar_colour(s, spec);
    return IM_COL32(int(c[0] * 255), int(c[1] * 255), int(c[2] * 255), 255);
  };
  const ImU32 text = IM_COL32(240, 240, 240, 255), edge = IM_COL32(230, 230, 230, 255);
  // top is hi, bottom is lo; 1.0 sits where the two halves meet
  const int segments = 32;
  for (int i = 0; i < segments; ++i) {
    const float a = float(i) / segments, b = float(i + 1) / segments;
    const float sa = hi + (lo - hi) * a, sb = hi + (lo - hi) * b;
    dl->AddRectFilledMultiColor(ImVec2(x0, y0 + (y1 - y0) * a), ImVec2(x1, y0 + (y1 - y0) * b), col(sa), col(sa),
                                col(sb), col(sb));
  }
  dl->AddRect(ImVec2(x0, y0), ImVec2(x1, y1), edge);
  dl->AddText(ImVec2(panel_x0 + pad, margin + pad * 0.5f), text, spec.scalar_label.c_str());
  for (float t : ticks) {
    // position is linear in s over [lo, hi]
    const float y = y0 + (y1 - y0) * (hi - t) / (hi - lo);
    const std::string label = tick_label(t);
    const ImVec2 size = ImGui::CalcTextSize(label.c_str());
    dl->AddLine(ImVec2(x0 - 4 * u, y), ImVec2(x0, y), edge);
    dl->AddText(ImVec2(x0 - 6 * u - size.x, y - size.y / 2), text, label.c_str());
  }
  auto swatch = [&](int k, ImU32 c, const std::string& label) {
    const float y = legend_y + k * line * 1.15f;
    dl->AddRectFilled(ImVec2(x0, y), ImVec2(x1, y + line), c);
    dl->AddRect(ImVec2(x0, y), ImVec2(x1, y + line), edge);
    const ImVec2 size = ImGui::CalcTextSize(label.c_str());
    dl->AddText(ImVec2(x0 - 6 * u - size.x, y), text, label.c_str());
  };
  const auto& f = kFlippedColour;
  int k = 0;
  swatch(k++, col(hi), "> " + tick_label(hi));
  if (!spec.sequential || lo > 0) swatch(k++, col(lo), "< " + tick_label(lo));
  swatch(k++, IM_COL32(int(f[0] * 255), int(f[1] * 255), int(f[2] * 255), 255), "flipped");
}

}  // namespace

void Renderer::queue_click(float x, float y) {
  impl_->mouse.push_back({ImVec2(x, y), true});
  impl_->mouse.push_back({ImVec2(x, y), false});
  impl_->mouse.push_back({ImVec2(-FLT_MAX, -FLT_MAX), false});  // away, so nothing stays hovered
}

const std::vector<ControlRect>& Renderer::control_rects() const { return impl_->rects; }

namespace {
// The constants of render(), each with its reason.
constexpr float kBackground[3] = {0.93f, 0.94f, 0.96f};  // a light grey that every heatmap colour stands out on
// Clip planes: near at this share of the camera distance (at least kMinNear m, for depth precision),
// far beyond the scene and the ground drawn around it.
constexpr float kMinNear = 1e-3f, kNearShare = 0.01f, kFarFactor = 10.0f, kFarGround = 4.0f;
constexpr float kParallelUp = 1e-6f;  // |fwd x up| below this: the camera looks along up, use the view's own x
// The key light over the camera's right shoulder, so that what the camera sees is lit.
constexpr float kLightRight = 0.45f, kLightUp = 0.6f;
constexpr float kSmoothCos = 0.766f;  // cos 40 degrees: obstacle faces closer than this share normals
constexpr float kFlipEdge = 0.05f;    // near-black outline of flipped triangles
constexpr float kWire = 0.2f;         // dark grey wireframe
}  // namespace

// One frame in GL's order: clear, camera, mesh buffers, ground, meshes, wireframe, overlay,
// resolve and read back; the GL state set early is relied on later, so it stays one function.
Image Renderer::render(const std::vector<DrawMesh>& meshes, const FrameSpec& spec, const Overlay* overlay) {
  Impl& r = *impl_;
  r.resize(spec.width, spec.height);
  glBindFramebuffer(GL_FRAMEBUFFER, r.msaa_fbo);
  glViewport(0, 0, spec.width, spec.height);
  glClearColor(kBackground[0], kBackground[1], kBackground[2], 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  glEnable(GL_MULTISAMPLE);

  const Vec3f eye = to_vec(spec.camera.eye), target = to_vec(spec.camera.target);
  const float dist = (eye - target).norm();
  const Mat4f view = look_at(eye, target, to_vec(spec.camera.up));
  const Mat4f proj =
      perspective(spec.camera.fov, float(spec.width) / spec.height, std::max(kMinNear, dist * kNearShare),
                  dist * kFarFactor + spec.ground_extent * kFarGround);
  const Mat4f vp = proj * view;
  // key light over the camera's right shoulder, so what the camera sees is lit
  const Vec3f fwd = (target - eye).normalized();
  Vec3f right = fwd.cross(to_vec(spec.camera.up));
  right = right.norm() > kParallelUp ? right.normalized() : Vec3f(view.row(0).head<3>().transpose());
  const Vec3f light = (-fwd + kLightRight * right + kLightUp * to_vec(spec.camera.up).normalized()).normalized();

  // meshes: unindexed triangles with smooth normals and a flat heatmap colour per triangle;
  // obstacles after the simulated meshes, so that the wireframe can leave them out
  auto& buf = r.buffer;
  buf.clear();
  std::vector<float> flipped_lines;
  size_t sim_vertices = 0;
  for (int pass = 0; pass < 2; ++pass) {
    for (const DrawMesh& m : meshes) {
      if (m.obstacle != (pass == 1)) continue;
      const size_t nv = m.xyz.size() / 3, nt = m.tris.size() / 3;
      auto P = [&](int i) { return Vec3f(m.xyz[3 * i], m.xyz[3 * i + 1], m.xyz[3 * i + 2]); };
      std::vector<Vec3f> fn(nt);  // area-weighted
      for (size_t t = 0; t < nt; ++t)
        fn[t] = (P(m.tris[3 * t + 1]) - P(m.tris[3 * t])).cross(P(m.tris[3 * t + 2]) - P(m.tris[3 * t]));
      std::vector<Vec3f> vn(nv, Vec3f::Zero());
      for (size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) vn[m.tris[3 * t + k]] += fn[t];
      for (auto& n : vn) n = n.norm() > 0 ? n.normalized() : Vec3f::UnitY();
      // obstacles: a corner's normal averages only the faces around its vertex within 40 degrees
      // of its own face, so a box's edges stay sharp while a sphere stays smooth
      std::vector<std::vector<int>> faces_of;
      if (m.obstacle) {
        faces_of.resize(nv);
        for (size_t t = 0; t < nt; ++t)
          for (int k = 0; k < 3; ++k) faces_of[m.tris[3 * t + k]].push_back(int(t));
      }
      auto corner_normal = [&](size_t t, int v) {
        if (!(fn[t].norm() > 0)) return vn[v];
        const Vec3f own = fn[t].normalized();
        Vec3f n = Vec3f::Zero();
        for (int f : faces_of[v])
          if (fn[f].normalized().dot(own) > kSmoothCos) n += fn[f];
        return n.norm() > 0 ? n.normalized() : own;
      };
      for (size_t t = 0; t < nt; ++t) {
        const bool flipped = !m.obstacle && !m.flipped.empty() && m.flipped[t];
        const auto col =
            m.obstacle ? kObstacleColour
            : flipped  ? kFlippedColour
                      : scalar_colour(m.strain.empty() ? (spec.sequential ? spec.strain_lo : 1.0f) : m.strain[t], spec);
        for (int k = 0; k < 3; ++k) {
          const int v = m.tris[3 * t + k];
          const Vec3f p = P(v);
          // a flipped triangle's vertex normals disagree with its face; shade it by its face
          const Vec3f n = m.obstacle ? corner_normal(t, v) : flipped ? fn[t].normalized() : vn[v];
          buf.insert(buf.end(), {p.x(), p.y(), p.z(), n.x(), n.y(), n.z(), col[0], col[1], col[2]});
          if (flipped) {
            const Vec3f q = P(m.tris[3 * t + (k + 1) % 3]);
            flipped_lines.insert(flipped_lines.end(), {p.x(), p.y(), p.z(), 0, 0, 0, kFlipEdge, kFlipEdge, kFlipEdge,
                                                       q.x(), q.y(), q.z(), 0, 0, 0, kFlipEdge, kFlipEdge, kFlipEdge});
          }
        }
      }
    }
    if (pass == 0) sim_vertices = buf.size() / 9;
  }
  const GLsizei mesh_vertices = GLsizei(buf.size() / 9);
  const size_t wire_start = buf.size() / 9;
  buf.insert(buf.end(), flipped_lines.begin(), flipped_lines.end());

  if (spec.ground) {
    const float e = spec.ground_extent, y = spec.ground_height, cx = target.x(), cz = target.z();
    const float quad[] = {cx - e, y, cz - e, cx + e, y, cz - e, cx + e, y, cz + e,
                          cx - e, y, cz - e, cx + e, y, cz + e, cx - e, y, cz + e};
    glUseProgram(r.ground_prog);
    glUniformMatrix4fv(glGetUniformLocation(r.ground_prog, "view_proj"), 1, GL_FALSE, vp.data());
    glUniform3fv(glGetUniformLocation(r.ground_prog, "eye"), 1, eye.data());
    glUniform1f(glGetUniformLocation(r.ground_prog, "spacing"), std::pow(10.0f, std::floor(std::log10(e))) / 4);
    glUniform1f(glGetUniformLocation(r.ground_prog, "extent"), e);
    glBindVertexArray(r.ground_vao);
    glBindBuffer(GL_ARRAY_BUFFER, r.ground_vbo);
    glBufferData(GL_ARRAY_BUFFER, sizeof quad, quad, GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLES, 0, 6);
  }

  if (!buf.empty()) {
    glUseProgram(r.mesh_prog);
    glUniformMatrix4fv(glGetUniformLocation(r.mesh_prog, "view_proj"), 1, GL_FALSE, vp.data());
    glUniform3fv(glGetUniformLocation(r.mesh_prog, "eye"), 1, eye.data());
    glUniform3fv(glGetUniformLocation(r.mesh_prog, "light_dir"), 1, light.data());
    glUniform1i(glGetUniformLocation(r.mesh_prog, "flat_colour"), 0);
    glBindVertexArray(r.vao);
    glBindBuffer(GL_ARRAY_BUFFER, r.vbo);
    glBufferData(GL_ARRAY_BUFFER, buf.size() * sizeof(float), buf.data(), GL_STREAM_DRAW);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 1.0f);
    glDrawArrays(GL_TRIANGLES, 0, mesh_vertices);
    glDisable(GL_POLYGON_OFFSET_FILL);
    glUniform1i(glGetUniformLocation(r.mesh_prog, "flat_colour"), 1);
    if (spec.wireframe) {
      glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
      glVertexAttrib3f(2, kWire, kWire, kWire);
      glDisableVertexAttribArray(2);
      glDrawArrays(GL_TRIANGLES, 0, GLsizei(sim_vertices));
      glEnableVertexAttribArray(2);
      glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
    }
    if (buf.size() / 9 > wire_start) glDrawArrays(GL_LINES, GLint(wire_start), GLsizei(buf.size() / 9 - wire_start));
    glBindVertexArray(0);
  }

  if (overlay) {
    ImGui::SetCurrentContext(r.imgui);
    ImGuiIO& io = ImGui::GetIO();
    io.DisplaySize = ImVec2(float(spec.width), float(spec.height));
    io.DeltaTime = 1.0f / 60.0f;
    // text and spacing scale with the frame (ui_scale), set before the frame starts
    const float u = ui_scale(spec);
    io.FontGlobalScale = u;
    ImGuiStyle style;
    ImGui::StyleColorsDark(&style);
    style.WindowRounding = 4.0f;
    style.ScaleAllSizes(u);
    ImGui::GetStyle() = style;
    ImGui_ImplOpenGL3_NewFrame();
    // auto-sized windows take their size from the previous frame: lay out once, then draw; a
    // queued click needs one frame per mouse state
    for (int pass = 0; pass < 2 || (overlay->panel && !r.mouse.empty()); ++pass) {
      if (overlay->panel && !r.mouse.empty()) {
        io.MousePos = r.mouse.front().pos;
        io.MouseDown[0] = r.mouse.front().down;
        r.mouse.pop_front();
      }
      ImGui::NewFrame();
      draw_overlay(*overlay, spec);
      if (overlay->panel) draw_panel(*overlay->panel, spec, r.rects);
      ImGui::Render();
    }
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  }

  // resolve the multisampled image and read it back, top row first
  glBindFramebuffer(GL_READ_FRAMEBUFFER, r.msaa_fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, r.fbo);
  glBlitFramebuffer(0, 0, spec.width, spec.height, 0, 0, spec.width, spec.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, r.fbo);
  Image img{spec.width, spec.height, std::vector<std::uint8_t>(size_t(spec.width) * spec.height * 4)};
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, spec.width, spec.height, GL_RGBA, GL_UNSIGNED_BYTE, img.rgba.data());
  const size_t row = size_t(spec.width) * 4;
  std::vector<std::uint8_t> tmp(row);
  for (int y = 0; y < spec.height / 2; ++y) {
    auto* a = img.rgba.data() + y * row;
    auto* b = img.rgba.data() + (spec.height - 1 - y) * row;
    std::copy(a, a + row, tmp.data());
    std::copy(b, b + row, a);
    std::copy(tmp.data(), tmp.data() + row, b);
  }
  if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
    char msg[64];
    std::snprintf(msg, sizeof msg, "OpenGL error 0x%04x while rendering", e);
    throw RenderError(msg);
  }
  return img;
}

}  // namespace taut
