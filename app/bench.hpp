#pragma once
// `taut bench strain`: the paper's strain-limiting comparisons (Figs. 2, 4, 6), ipm against SDPA
// and Narain et al.'s method, and ipm's scaling with mesh size. Writes DIR/bench.json, one CSV
// trace per solver and case (DIR/traces/), and plots of error against time (DIR/plots/).
#include <optional>
#include <string>
#include <vector>

namespace taut {

struct BenchOptions {
  std::string out;
  std::vector<std::string> cases;  // empty: all
  bool quick = false;              // small meshes only (a smoke test of the whole pipeline)
  bool plots = true;
  bool sdpa_everywhere = false;  // also run sdpa on the large cases (slow: about a minute each)
  int repeats = 1;               // dynamic cases: runs per mode, one after the other (medians over runs)
};

// Exit status: 0 done, 1 a solver failed where it must not (ipm or sdpa not optimal), 2 bad input.
int bench_strain(const BenchOptions& opt);

struct BenchRenderOptions {
  std::string out;
  int frames = 30;  // timed frames (after one untimed warm-up)
  int width = 1280, height = 720;
  int triangles = 10000;  // about: a square grid of that many
};

// `taut bench render`: render time (drawing and reading back, no PNG) of a heatmap frame with the
// overlay; writes DIR/bench.json and DIR/frame.png. Exit status: 0 done, 1 rendering failed, 2 bad input.
int bench_render(const BenchRenderOptions& opt);

struct BenchCollisionOptions {
  std::string out;
  std::vector<std::string> scenes;     // names under scenes_dir, or paths to .lua files; empty: the default five
  std::string scenes_dir;              // empty: ./assets/scenes if it exists, else the source tree's
  std::optional<int> steps;            // overrides every scene's step count (and --quick)
  bool quick = false;                  // at most the first 10 steps of each scene
  std::vector<std::string> responses;  // empty: sdp, iiz and iiz+sl
  bool plots = true;
  std::string command;  // the command line, for bench.json
};

// `taut bench collision`: the paper's Table 1, collision handling with sdp (ours) against iiz
// (Harmon et al.) and iiz+sl (iiz alternated with the strain stage) on the same scenes and detection. Writes
// DIR/bench.json, DIR/traces/SCENE_RESPONSE.csv and DIR/plots/SCENE.png (docs/bench.md). Exit status: 0 done, 1 an sdp
// run failed (or writing failed), 2 bad input (a missing scene, a scene without collisions).
int bench_collision(const BenchCollisionOptions& opt);

struct BenchStabilityOptions {
  std::string out;
  std::vector<std::string> cases;  // empty: all (and the convergence study, "convergence")
  bool quick = false;              // a reduced matrix (under 3 minutes on a 2-core machine)
  bool timing_rules = true;        // false: the budget and substep-spread rules are reported, not enforced
  bool plots = true;
  std::string command;
};

// `taut bench stability`: the matrix of stiff and extreme cases (docs/bench.md). Writes
// DIR/stability.json, DIR/stability.md, DIR/stability.png and each cell's scene under DIR/scenes/.
// Exit status: 0 every cell passed, 1 some cell failed (or writing failed), 2 bad input.
int bench_stability(const BenchStabilityOptions& opt);

// CPU model and thread counts, for bench.json.
std::string machine_description();

// The cases each bench runs (what --case and --scene accept), for `bench all --list`.
std::vector<std::string> strain_case_names(bool quick);
const std::vector<std::string>& collision_default_scenes();
std::vector<std::string> stability_case_names(bool quick);

struct BenchAllOptions {
  std::string out;
  bool quick = false;
  bool list = false;  // print the cells' commands instead of running them
  bool plots = true;
  bool timing_rules = true;  // stability: false reports its time rules without failing cells on them
  std::string data;          // the ccd-queries folder; empty: $TAUT_TEST_DATA/ccd-queries or ../shared/data/ccd-queries
  std::string program;       // the taut the listed commands run; empty: this executable
  std::string guard;         // figures a correctness regression is measured against (collect --guard)
  int threads = 0;           // passed on to every cell (0: their default)
};

// `taut bench all`: every bench as independent cells (one command each: DIR/cells/NAME/), run
// one after the other or listed for GNU parallel or a job array, then collected into
// DIR/summary.md (docs/bench.md, "All benches"). Exit status: 0 every cell ran and the guard (if
// any) held, 1 a cell failed or the guard found a regression, 2 bad input.
int bench_all(const BenchAllOptions& opt);

struct BenchCollectOptions {
  std::vector<std::string> dirs;  // searched recursively for bench.json and stability.json
  std::string out;
  std::string guard;
  bool plots = true;
};

// `taut bench collect`: merges bench outputs (of one machine or many) into OUT/summary.md,
// OUT/summary.json and OUT/csv/BENCH.csv; times are only ever set beside times of the same machine.
// With a guard file, checks every correctness figure against it. Exit status: 0 done (and the
// guard held), 1 the guard found a regression (each on stderr) or writing failed, 2 bad input.
int bench_collect(const BenchCollectOptions& opt);

}  // namespace taut
