// taut: strain-limited cloth and soft-solid simulation (see README.md and docs/).
#include <omp.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "app/bench.hpp"
#include "app/ccd_queries.hpp"
#include "app/cli.hpp"
#include "app/presets.hpp"
#include "app/provenance.hpp"
#include "app/repl.hpp"
#include "app/run.hpp"
#include "app/snapshot.hpp"

// Long because it declares every subcommand and flag in one place, as CLI11 reads them (and as
// --help prints them); each subcommand's work is a function of its own in app/.
int main(int argc, char** argv) {
  taut::ensure_wait_policy(argv);
  namespace cli = taut::cli;
  CLI::App app{
      "taut: simulates cloth and soft solids with hard strain limits; scenes are Lua scripts,\n"
      "results are a JSON report and headless-rendered frames with strain heatmaps."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("taut ") + taut::tool_version());
  taut::set_command_line(argc, argv);

  taut::RunOptions run;
  int threads = 0;
  double memory_mb = double(run.limits.memory_bytes >> 20);
  CLI::App* cmd = app.add_subcommand(
      "run", "Simulate a scene: writes OUT/report.json, OUT/frames/NNNN.png and (--export) OUT/meshes/");
  cmd->add_option("scene", run.scene, "Scene script (Lua), e.g. assets/scenes/hanging_cloth.lua")->required();
  cmd->add_option("--out,-o", run.out, "Output directory (created if missing)")->required();
  cmd->add_option("--steps", run.steps, "Number of steps (overrides the scene's 'steps')")
      ->check(cli::integer_at_least(0));
  cmd->add_option("--every", run.every, "Steps between frames (overrides the scene's render.every)")
      ->check(cli::integer_at_least(1));
  cmd->add_flag("!--no-frames", run.frames, "Write no images (no GL context is created)");
  cmd->add_flag("--quiet,-q", run.quiet,
                "No progress on stderr (rewritten in place on a terminal, else a line every 5 s) and no summary on "
                "stdout; warnings and errors still go to stderr");
  cmd->add_option("--checkpoint-every", run.checkpoint_every,
                  "Write the whole run state to OUT/checkpoints/step_NNNNNNNN.ckpt after every N steps (the newest "
                  "two are kept; SIGINT and SIGTERM always write one)")
      ->check(cli::integer_at_least(1));
  cmd->add_flag("--resume", run.resume,
                "Continue from the newest checkpoint in OUT/checkpoints: the same report figures and frames as an "
                "uninterrupted run (the scene, its meshes and the frame and export options must be unchanged; "
                "--steps may grow)");
  cmd->add_flag("--strict", run.strict,
                "Fail the run (exit 1) at the first step that breaks a guarantee (contacts left, an element "
                "turned over, a strain limit missed by more than 1e-6) instead of finishing it degraded (exit 3); "
                "the scene key strict = true does the same");
  cmd->add_flag("--contact-sheet", run.contact_sheet,
                "Also write OUT/contact_sheet.png: the frames about 320 pixels wide, tiled row by row, each "
                "labelled with its step (at most 64, evenly spaced; the report's summary.contact_sheet lists which)");
  cmd->add_option("--export", run.export_format,
                  "Also write the simulated meshes at every frame (frame 0 = initial state, then every render.every "
                  "steps, with or without --no-frames) in OUT/meshes/: obj or ply, NNNN.EXT holding every mesh's "
                  "surface (solids: their boundary); vtk, a ParaView series (series.pvd, NNNN.vtu: triangles and "
                  "tetrahedra with their strain, points with velocity); pc2, per mesh its rest surface NAME.obj and "
                  "a Blender point cache NAME.pc2 (docs/scenes.md, \"Exporting meshes\")")
      ->check(cli::one_of({"obj", "ply", "vtk", "pc2"}));
  cmd->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(cli::integer_at_least(1));
  cmd->add_option("--lua-instructions", run.limits.instructions, "Instruction budget per call into the scene script")
      ->check(cli::integer_at_least(1))
      ->capture_default_str();
  cmd->add_option("--lua-memory-mb", memory_mb, "Memory limit of the scene script, MiB")
      ->check(cli::number_above(0))
      ->capture_default_str();
  cmd->add_option("--lua-seconds", run.limits.seconds, "Wall-time limit per call into the scene script, s")
      ->check(cli::number_above(0))
      ->capture_default_str();
  cmd->footer(
      "Exit status: 0 success, every step's guarantees held; 1 failure during the run (names the step and\n"
      "stage; the report includes the failing step); 2 bad input; 3 the run finished but some step broke a\n"
      "guarantee (a warning line per step, summary.status \"degraded\"); 130 or 143 stopped by SIGINT or\n"
      "SIGTERM (the step in progress abandoned; report, checkpoint and last frame written; --resume goes on).\n"
      "Scene format: docs/scenes.md. Report format: docs/report.md.");
  taut::SnapshotOptions snap;
  double snap_memory_mb = memory_mb;
  CLI::App* snap_cmd = app.add_subcommand(
      "snapshot", "Render a scene's frames as 'run' does and compare each NNNN.png with REF/NNNN.png");
  snap_cmd->add_option("scene", snap.run.scene, "Scene script (Lua)")->required();
  snap_cmd->add_option("--ref", snap.ref, "Directory of the reference frames NNNN.png")->required();
  snap_cmd->add_flag("--update", snap.update, "Write (or overwrite) the references instead of comparing; exits 0");
  snap_cmd->add_option("--out,-o", snap.run.out,
                       "Where a failing frame's actual image NNNN.png and NNNN_diff.png go, and report.json "
                       "(default: TMPDIR/taut-snapshot/SCENE)");
  snap_cmd->add_option("--steps", snap.run.steps, "Number of steps (overrides the scene's 'steps')")
      ->check(cli::integer_at_least(0));
  snap_cmd->add_option("--every", snap.run.every, "Steps between frames (overrides render.every)")
      ->check(cli::integer_at_least(1));
  snap_cmd->add_option("--tolerance", snap.tolerance, "Largest fraction of a frame's pixels that may differ")
      ->check(cli::number_in(0, 1))
      ->capture_default_str();
  snap_cmd
      ->add_option("--threshold", snap.threshold,
                   "A pixel differs when some channel differs by more than this (0..255)")
      ->check(cli::integer_in(0, 255))
      ->capture_default_str();
  snap_cmd->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(cli::integer_at_least(1));
  snap_cmd
      ->add_option("--lua-instructions", snap.run.limits.instructions,
                   "Instruction budget per call into the scene script")
      ->check(cli::integer_at_least(1))
      ->capture_default_str();
  snap_cmd->add_option("--lua-memory-mb", snap_memory_mb, "Memory limit of the scene script, MiB")
      ->check(cli::number_above(0))
      ->capture_default_str();
  snap_cmd->add_option("--lua-seconds", snap.run.limits.seconds, "Wall-time limit per call into the scene script, s")
      ->check(cli::number_above(0))
      ->capture_default_str();
  snap_cmd->footer(
      "Exit status: 0 every frame matches (or --update wrote the references), 1 a frame differs, a\n"
      "reference is missing or extra, or the run failed; 2 bad input. See docs/snapshots.md.");
  taut::ReplOptions repl;
  double repl_memory_mb = memory_mb;
  CLI::App* repl_cmd =
      app.add_subcommand("repl",
                         "Drive a scene from stdin without a display: one Lua command a line, one reply line each\n"
                         "('ok', 'error: ...' or what the command prints); snapshots go to OUT/NAME.png");
  repl_cmd->add_option("scene", repl.scene, "Scene script (Lua)")->required();
  repl_cmd->add_option("--out,-o", repl.out, "Directory of the snapshots (created if missing)")->required();
  repl_cmd->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(cli::integer_at_least(1));
  repl_cmd
      ->add_option("--lua-instructions", repl.limits.instructions, "Instruction budget per command (and for the scene)")
      ->check(cli::integer_at_least(1))
      ->capture_default_str();
  repl_cmd->add_option("--lua-memory-mb", repl_memory_mb, "Memory limit of each command's Lua state, MiB")
      ->check(cli::number_above(0))
      ->capture_default_str();
  repl_cmd
      ->add_option("--lua-seconds", repl.limits.seconds,
                   "Wall-time limit per command (checked while its Lua code runs), s")
      ->check(cli::number_above(0))
      ->capture_default_str();
  repl_cmd->footer(
      "Commands: step(n), snapshot(name), set(key, value), click(label), stats(), quit().\n"
      "set keys: strain_limits {lo, hi}, solver ipm|sdpa|narain, mode global|local, wireframe,\n"
      "ground, overlay, paused (booleans). click labels: Pause, Step, Wireframe, Ground, ipm, sdpa,\n"
      "narain. Exit status: 0 after quit() or the end of input, 2 bad input. See docs/repl.md.");
  taut::BenchOptions bench;
  CLI::App* bench_cmd =
      app.add_subcommand("bench", "Benchmarks: strain limiting, collision handling, stability, rendering, all of them");
  bench_cmd->require_subcommand(1);
  CLI::App* bstrain = bench_cmd->add_subcommand(
      "strain",
      "Strain limiting: the paper's Figs. 2, 4 and 6, ipm against sdpa and narain, ipm's scaling.\n"
      "Writes OUT/bench.json, OUT/traces/CASE_SOLVER.csv and OUT/plots/CASE.png");
  bstrain->add_option("--out,-o", bench.out, "Output directory (created if missing)")->required();
  bstrain->add_option("--case", bench.cases,
                      "Run only these cases (fig4_099, fig4_090, fig2, fig6, three_solvers, scale_N, and the\n"
                      "dynamic ones: dynamic_tight, dynamic_large, dynamic_heavy, dynamic_hanging_cloth)");
  bstrain
      ->add_option("--repeat", bench.repeats,
                   "Dynamic cases: runs per mode, one after the other; medians over the runs (default 1)")
      ->check(cli::integer_in(1, 100));
  bstrain->add_flag("--quick", bench.quick, "Small meshes only: checks the pipeline in seconds, not the figures");
  bstrain->add_flag("!--no-plots", bench.plots, "Write no plots (no python3 needed)");
  bstrain->add_flag("--sdpa-everywhere", bench.sdpa_everywhere,
                    "Also run sdpa on the large cases (about a minute each)");
  bstrain->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(cli::integer_at_least(1));
  bstrain->footer(
      "Exit status: 0 done, 1 ipm or sdpa did not reach optimal somewhere (or writing failed), 2 bad input.\n"
      "See docs/solvers.md for what each case measures.");
  taut::BenchCollisionOptions bcoll;
  int bcoll_steps = 0;
  CLI::App* bcoll_cmd = bench_cmd->add_subcommand(
      "collision",
      "Collision handling: the paper's Table 1, sdp (ours) against iiz (Harmon et al.) and iiz+sl\n"
      "(iiz alternated with the strain stage, ARCSim's order) on the same scenes and detection,\n"
      "stepped as 'run' does without frames, with the guarantees each reached. Writes OUT/bench.json,\n"
      "OUT/traces/SCENE_RESPONSE.csv and OUT/plots/SCENE.png");
  bcoll_cmd->add_option("--out,-o", bcoll.out, "Output directory (created if missing)")->required();
  bcoll_cmd->add_option("--scene", bcoll.scenes,
                        "Run only these scenes: names in --scenes-dir, or paths to .lua files (default: "
                        "ball_hits_cloth, ball_three_layers, twisting_cloth, funnel, mannequin)");
  bcoll_cmd->add_option("--scenes-dir", bcoll.scenes_dir,
                        "Where the scene names are found (default: assets/scenes here, else the source tree's)");
  CLI::Option* bcoll_steps_opt = bcoll_cmd
                                     ->add_option("--steps", bcoll_steps,
                                                  "Steps per scene (overrides the "
                                                  "scene's 'steps' and --quick)")
                                     ->check(cli::integer_at_least(0));
  bcoll_cmd->add_option("--response", bcoll.responses, "Run only these responses (default: sdp, iiz, iiz+sl)");
  bcoll_cmd->add_flag("--quick", bcoll.quick, "The first 10 steps of each scene: checks the pipeline, not the table");
  bcoll_cmd->add_flag("!--no-plots", bcoll.plots, "Write no plots (no python3 needed)");
  bcoll_cmd->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(cli::integer_at_least(1));
  bcoll_cmd->footer(
      "Exit status: 0 done (iiz and iiz+sl failures are recorded, not fatal: they are the baselines),\n"
      "1 an sdp run failed (or writing failed), 2 bad input (a missing scene file, a scene without\n"
      "collisions, an unknown --response).\n"
      "See docs/bench.md for the figures and bench.json.");
  taut::BenchStabilityOptions bstab;
  CLI::App* bstab_cmd = bench_cmd->add_subcommand(
      "stability",
      "Stiff and extreme cases: a matrix of cells (stiffness, solids, dt, tight and wide limits, 18k\n"
      "triangles, heavy loads, a forced twist, pins pulled apart, fast balls, slivers, a crumpled mesh,\n"
      "1 cm and 1 km sheets, convergence), each stepped as 'run' does. Writes OUT/stability.json,\n"
      "OUT/stability.md, OUT/stability.png and each cell's scene as OUT/scenes/CASE.lua");
  bstab_cmd->add_option("--out,-o", bstab.out, "Output directory (created if missing)")->required();
  bstab_cmd->add_option("--case", bstab.cases, "Run only these cells (names as in stability.md; 'convergence')");
  bstab_cmd->add_flag("--quick", bstab.quick, "A reduced matrix: smaller and shorter cells, under 3 minutes here");
  bstab_cmd->add_flag("!--no-plots", bstab.plots, "Write no plot (no python3 needed)");
  bstab_cmd->add_flag("!--no-timing-rules", bstab.timing_rules,
                      "Report the time rules (a cell's budget, a substep over 20 times the median)\n"
                      "without failing a cell on them: for CI and shared machines, where timings are noise");
  bstab_cmd->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(cli::integer_at_least(1));
  bstab_cmd->footer(
      "A cell passes when nothing is NaN or infinite, every step holds every guarantee (or the expected\n"
      "clean stop happens), the energy does not grow in cells without driving input, no substep takes\n"
      "more than 20 times the cell's median and the cell keeps to its time budget (these two time\n"
      "rules are only reported with --no-timing-rules). Exit status: 0 every cell passed, 1 some cell\n"
      "failed (or writing failed), 2 bad input. See docs/bench.md.");
  taut::BenchRenderOptions brender;
  CLI::App* brender_cmd = bench_cmd->add_subcommand(
      "render",
      "Render time of a heatmap frame with the overlay (drawing and read-back, no PNG), median over\n"
      "FRAMES frames. Writes OUT/bench.json and OUT/frame.png");
  brender_cmd->add_option("--out,-o", brender.out, "Output directory (created if missing)")->required();
  brender_cmd->add_option("--frames", brender.frames, "Timed frames")
      ->check(cli::integer_at_least(1))
      ->capture_default_str();
  brender_cmd->add_option("--triangles", brender.triangles, "Triangles of the sheet (about)")
      ->check(cli::integer_in(2, 2000000))
      ->capture_default_str();
  brender_cmd->add_option("--width", brender.width, "Frame width")
      ->check(cli::integer_in(16, 8192))
      ->capture_default_str();
  brender_cmd->add_option("--height", brender.height, "Frame height")
      ->check(cli::integer_in(16, 8192))
      ->capture_default_str();
  brender_cmd->footer("Exit status: 0 done, 1 rendering failed, 2 bad input. See docs/snapshots.md.");
  taut::BenchAllOptions ball;
  CLI::App* ball_cmd = bench_cmd->add_subcommand(
      "all",
      "Every bench as independent cells (a command each: strain per case, collision per scene,\n"
      "stability per cell, render, ccd-queries on the shared data when present), run one after the\n"
      "other into OUT/cells/NAME, then collected into OUT/summary.md, OUT/summary.json and OUT/csv/");
  ball_cmd->add_option("--out,-o", ball.out, "Output directory (created if missing)")->required();
  ball_cmd->add_flag("--quick", ball.quick, "Every bench's reduced set (the pipeline in minutes, not the figures)");
  ball_cmd->add_flag("--list", ball.list,
                     "Print the cells' commands, one per line, instead of running them (for GNU parallel or a job\n"
                     "array); then 'taut bench collect OUT/cells --out OUT' merges what they wrote");
  ball_cmd->add_flag("!--no-plots", ball.plots, "Write no plots (no python3 needed)");
  ball_cmd->add_flag("!--no-timing-rules", ball.timing_rules,
                     "Stability cells report their time rules without failing on them (CI, shared machines)");
  ball_cmd->add_option("--data", ball.data,
                       "Labelled CCD queries (default: $TAUT_TEST_DATA/ccd-queries, else ../shared/data/ccd-queries;\n"
                       "the ccd cell is skipped, and says so, where there are none)");
  ball_cmd->add_option("--program", ball.program,
                       "The taut the cells run (default: this executable's absolute path; 'taut' where it is on\n"
                       "every machine's PATH)");
  ball_cmd->add_option("--guard", ball.guard,
                       "Fail (exit 1) when a correctness figure breaks a rule of this file, e.g. bench/guard.json");
  ball_cmd->add_option("--threads", ball.threads, "OpenMP threads of every cell (default: all cores)")
      ->check(cli::integer_at_least(1));
  ball_cmd->footer(
      "Exit status: 0 every cell exited 0 (and the guard held), 1 some cell failed or the guard found a\n"
      "regression (each named on stderr and in summary.md), 2 bad input. See docs/bench.md, \"All benches\".");
  taut::BenchCollectOptions bcollect;
  CLI::App* bcollect_cmd = bench_cmd->add_subcommand(
      "collect",
      "Merge bench outputs (bench.json, stability.json; of one machine or many) into OUT/summary.md,\n"
      "OUT/summary.json and OUT/csv/BENCH.csv, each row naming its machine");
  bcollect_cmd->add_option("dirs", bcollect.dirs, "Folders searched for results (recursively)")->required();
  bcollect_cmd->add_option("--out,-o", bcollect.out, "Output directory (created if missing)")->required();
  bcollect_cmd->add_option("--guard", bcollect.guard,
                           "Fail (exit 1) when a correctness figure breaks a rule of this file, e.g. bench/guard.json");
  bcollect_cmd->add_flag("!--no-plots", bcollect.plots, "Write no plots (no python3 needed)");
  bcollect_cmd->footer(
      "Exit status: 0 done (and the guard held), 1 the guard found a regression (each on stderr) or\n"
      "writing failed, 2 bad input (no results, unreadable files, a bad guard file).");
  taut::CcdQueriesOptions ccdq;
  CLI::App* ccd_cmd =
      app.add_subcommand("ccd-queries",
                         "Score the continuous collision detection on labelled queries (DIR/<scene>/<kind>/*.csv,\n"
                         "kind vertex-face or edge-edge): false negatives, false positives, time per query");
  ccd_cmd->add_option("dir", ccdq.dir, "Query folder, e.g. ../shared/data/ccd-queries")->required();
  ccd_cmd->add_flag("--json", ccdq.json, "Print the figures as JSON");
  ccd_cmd->add_flag("--verbose,-v", ccdq.verbose, "Also name every false positive on stderr");
  ccd_cmd->add_option("--out,-o", ccdq.out,
                      "Also write the figures, with provenance, to OUT/bench.json (a bench cell)");
  ccd_cmd->add_option("--repeat", ccdq.repeat, "Passes over the data (timings cover all passes)")
      ->check(cli::integer_at_least(1))
      ->capture_default_str();
  ccd_cmd->add_option("--thickness", ccdq.thickness, "Minimum separation d (labels are for d = 0)")
      ->check(cli::number_at_least(0))
      ->capture_default_str();
  ccd_cmd
      ->add_option("--tolerance", ccdq.tolerance, "Size, relative to the query, below which a box counts as a contact")
      ->check(cli::number_at_least(0))
      ->capture_default_str();
  ccd_cmd->footer(
      "Exit status: 0 no false negative, 1 some false negative (each is named on stderr),\n"
      "2 bad input (a malformed file, named with its line). Method and figures: docs/collisions.md.");
  bool presets_json = false;
  CLI::App* presets_cmd = app.add_subcommand(
      "presets",
      "List the material presets (measured fabrics of Wang et al. 2011): each specimen, the linear cloth\n"
      "fitted to it (materials = { m = { preset = NAME } }) and how well it fits; see docs/scenes.md");
  presets_cmd->add_flag("--json", presets_json, "Print the list as JSON");
  app.footer("Run 'taut run --help' for the options of a command.");

  cli::name_types(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s\n", cli::parse_error_line(app, e).c_str());
    return 2;
  }
  if (threads > 0) omp_set_num_threads(threads);
  run.limits.memory_bytes = std::size_t(memory_mb * (1 << 20));
  if (cmd->parsed()) return taut::run_command(run);
  if (snap_cmd->parsed()) {
    snap.run.limits.memory_bytes = std::size_t(snap_memory_mb * (1 << 20));
    return taut::snapshot_command(snap);
  }
  if (repl_cmd->parsed()) {
    repl.limits.memory_bytes = std::size_t(repl_memory_mb * (1 << 20));
    return taut::repl_command(repl);
  }
  if (bstrain->parsed()) return taut::bench_strain(bench);
  if (bcoll_cmd->parsed()) {
    if (*bcoll_steps_opt) bcoll.steps = bcoll_steps;
    for (int i = 0; i < argc; ++i) bcoll.command += (i ? " " : "") + std::string(i ? argv[i] : "taut");
    return taut::bench_collision(bcoll);
  }
  if (bstab_cmd->parsed()) {
    for (int i = 0; i < argc; ++i) bstab.command += (i ? " " : "") + std::string(i ? argv[i] : "taut");
    return taut::bench_stability(bstab);
  }
  if (brender_cmd->parsed()) return taut::bench_render(brender);
  if (ball_cmd->parsed()) return taut::bench_all(ball);
  if (bcollect_cmd->parsed()) return taut::bench_collect(bcollect);
  if (ccd_cmd->parsed()) return taut::ccd_queries_command(ccdq);
  if (presets_cmd->parsed()) return taut::presets_command(presets_json);
  return 2;
}
