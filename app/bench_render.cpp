// `taut bench render`: how long one heatmap frame with the overlay takes to draw and read back.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "app/bench.hpp"
#include "app/provenance.hpp"
#include "app/report.hpp"
#include "app/util.hpp"
#include "render/renderer.hpp"

namespace fs = std::filesystem;

namespace taut {

namespace {

// A rippled square sheet of n x n cells (2 n^2 triangles) with strain varying across the whole
// heatmap range and a sprinkling of flipped triangles, so every code path of a real frame is drawn.
DrawMesh rippled_sheet(int n) {
  DrawMesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float u = float(i) / n - 0.5f, v = float(j) / n - 0.5f;
      m.xyz.insert(m.xyz.end(), {u, 0.04f * std::sin(12 * u) * std::cos(9 * v), v});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.tris.insert(m.tris.end(), {a, b, d, a, d, c});
      for (int k = 0; k < 2; ++k) {
        const float s = 1.0f + 0.15f * std::sin(0.3f * i + 0.2f * j + k);
        m.strain.push_back(s);
        m.flipped.push_back((i * 7 + j * 13 + k) % 101 == 0);
      }
    }
  return m;
}

}  // namespace

int bench_render(const BenchRenderOptions& opt) {
  std::error_code ec;
  fs::create_directories(opt.out, ec);
  if (ec || !fs::is_directory(opt.out)) {
    std::fprintf(stderr, "taut: --out %s: cannot create directory: %s\n", opt.out.c_str(), ec.message().c_str());
    return 2;
  }
  const int n = std::max(1, int(std::lround(std::sqrt(opt.triangles / 2.0))));
  const std::vector<DrawMesh> meshes{rippled_sheet(n)};
  FrameSpec spec;
  spec.width = opt.width;
  spec.height = opt.height;
  spec.camera.eye = {0.6f, 0.7f, 0.9f};
  spec.camera.target = {0, 0, 0};
  spec.ground_height = -0.3f;
  spec.ground_extent = 3;
  spec.strain_lo = 0.9f;
  spec.strain_hi = 1.1f;
  Overlay overlay;
  overlay.title = "bench render";
  // as many rows as a run's overlay has
  for (const char* k : {"frame", "step", "time", "max strain", "min strain", "violation", "flipped", "newton",
                        "strain solver", "integrate", "strain", "finish", "measure"})
    overlay.rows.emplace_back(k, "12.3456");

  nlohmann::json out = {{"bench", "render"}, {"provenance", provenance()}, {"machine", machine_description()},       {"width", opt.width},
                        {"height", opt.height}, {"triangles", meshes[0].tris.size() / 3}, {"frames", opt.frames}};
  try {
    const Stopwatch t_ctx;
    auto gl = HeadlessContext::create();
    Renderer renderer;
    out["renderer"] = gl->description();
    out["provenance"]["renderer"] = gl->description();
    out["context_s"] = t_ctx.seconds();
    // the first frame compiles shaders and fills caches; a run pays that once
    const Stopwatch t_first;
    Image img = renderer.render(meshes, spec, &overlay);
    out["first_frame_s"] = t_first.seconds();
    std::vector<double> times;
    for (int f = 0; f < opt.frames; ++f) {
      const Stopwatch t0;
      img = renderer.render(meshes, spec, &overlay);
      times.push_back(t0.seconds());
    }
    out["render_s"] = {{"median", median(times)},
                       {"min", *std::min_element(times.begin(), times.end())},
                       {"max", *std::max_element(times.begin(), times.end())}};
    write_png((fs::path(opt.out) / "frame.png").string(), img);
    write_json((fs::path(opt.out) / "bench.json").string(), out);
    std::printf("render: %dx%d, %zu triangles, overlay: median %.2f ms over %d frames (%s)\n", opt.width, opt.height,
                meshes[0].tris.size() / 3, 1e3 * median(times), opt.frames, gl->description().c_str());
    std::printf("bench: %s\n", (fs::path(opt.out) / "bench.json").string().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taut: bench render: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace taut
