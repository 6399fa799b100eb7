#include "app/snapshot.hpp"

#include <cstdio>
#include <filesystem>
#include <regex>
#include <vector>

#include "render/compare.hpp"
#include "render/headless.hpp"

namespace fs = std::filesystem;

namespace taut {

namespace {

std::string frame_name(int frame, const char* suffix = "") {
  char name[32];
  std::snprintf(name, sizeof name, "%04d%s.png", frame, suffix);
  return name;
}

// NNNN.png in dir (and, with diffs, NNNN_diff.png); the numbers of the plain ones
std::vector<int> numbered_pngs(const fs::path& dir, bool remove, bool diffs) {
  static const std::regex plain(R"((\d{4,9})\.png)"), diff(R"(\d{4,9}_diff\.png)");
  std::vector<int> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    std::smatch m;
    if (std::regex_match(name, m, plain)) {
      found.push_back(std::stoi(m[1]));
    } else if (!(diffs && std::regex_match(name, diff))) {
      continue;
    }
    if (remove) fs::remove(e.path(), ec);
  }
  return found;
}

struct FrameResult {
  bool ok = false;
  std::string message;  // why it failed
};

}  // namespace

// One function: the comparison runs inside run_command's frame callback and its results are
// reported after the run, so the callback and the report share their locals.
int snapshot_command(SnapshotOptions opt) {
  const fs::path ref(opt.ref);
  if (opt.run.out.empty())
    opt.run.out = (fs::temp_directory_path() / "taut-snapshot" / fs::path(opt.run.scene).stem()).string();
  const fs::path out(opt.run.out);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) {
    std::fprintf(stderr, "taut: --out %s: cannot create directory: %s\n", opt.run.out.c_str(), ec.message().c_str());
    return 2;
  }
  // what an earlier failing comparison left would read as this run's failures
  numbered_pngs(out, true, true);

  std::vector<Image> rendered;  // --update: kept until the run has succeeded
  std::vector<FrameResult> results;
  opt.run.quiet = true;
  opt.run.frames = true;
  opt.run.overlay_wall_times = false;  // the one part of a frame that is not reproducible
  opt.run.on_frame = [&](int frame, const Image& img) {
    if (opt.update) {
      rendered.push_back(img);
      return;
    }
    const fs::path ref_png = ref / frame_name(frame);
    FrameResult r;
    char buf[160];
    if (!fs::exists(ref_png)) {
      r.message = "missing reference " + ref_png.string() + " (run with --update to create it)";
    } else {
      try {
        const ImageDiff d = compare_images(img, read_png(ref_png.string()), opt.threshold);
        r.ok = d.fraction <= opt.tolerance;
        std::snprintf(buf, sizeof buf, "%.3f%% of pixels differ by more than %d/255 (tolerance %.3f%%, largest %d)",
                      100 * d.fraction, opt.threshold, 100 * opt.tolerance, d.max_difference);
        r.message = buf;
        if (!r.ok) write_png((out / frame_name(frame, "_diff")).string(), d.diff);
      } catch (const RenderError& e) {
        r.message = e.what();  // unreadable reference or a different size
      }
    }
    if (!r.ok) write_png((out / frame_name(frame)).string(), img);
    results.push_back(std::move(r));
  };

  const int rc = run_command(opt.run);
  // the run has said why (2 bad input, 1 failed run); a degraded run (3) still made its frames,
  // and the snapshot compares those (the scenes include some that break limits on purpose)
  if (rc != 0 && rc != 3) return rc;
  const int frames = opt.update ? int(rendered.size()) : int(results.size());
  if (frames == 0) {
    std::fprintf(stderr, "taut: %s: the scene renders no frames (render = false)\n", opt.run.scene.c_str());
    return 2;
  }

  if (opt.update) {
    fs::create_directories(ref, ec);
    if (ec || !fs::is_directory(ref)) {
      std::fprintf(stderr, "taut: --ref %s: cannot create directory: %s\n", opt.ref.c_str(), ec.message().c_str());
      return 2;
    }
    try {
      // each file through a temporary renamed into place; frames the run no longer makes go
      for (int f : numbered_pngs(ref, false, false))
        if (f >= frames) fs::remove(ref / frame_name(f), ec);
      for (int f = 0; f < frames; ++f) write_png((ref / frame_name(f)).string(), rendered[f]);
    } catch (const RenderError& e) {
      std::fprintf(stderr, "taut: %s\n", e.what());
      return 1;
    }
    std::printf("%s: wrote %d references to %s\n", opt.run.scene.c_str(), frames, ref.string().c_str());
    return 0;
  }

  int failed = 0;
  for (int f = 0; f < frames; ++f) {
    const FrameResult& r = results[f];
    failed += !r.ok;
    std::printf("%s %s: %s\n", frame_name(f).c_str(), r.ok ? "ok  " : "FAIL", r.message.c_str());
  }
  for (int f : numbered_pngs(ref, false, false))
    if (f >= frames) {
      ++failed;
      std::printf("%s FAIL: reference %s has no frame: the run made %d (run with --update to remove it)\n",
                  frame_name(f).c_str(), (ref / frame_name(f)).string().c_str(), frames);
    }
  if (failed) {
    std::printf("%s: %d of %d frames differ from %s; actual frames and diffs in %s\n", opt.run.scene.c_str(), failed,
                frames, ref.string().c_str(), out.string().c_str());
    return 1;
  }
  std::printf("%s: %d frames match %s\n", opt.run.scene.c_str(), frames, ref.string().c_str());
  return 0;
}

}  // namespace taut
