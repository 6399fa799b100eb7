#!/usr/bin/env bash
# The taut command end to end: help, exit statuses, messages, what a run leaves.
# usage: cli_test.sh TAUT_BINARY SOURCE_DIR
set -u
taut=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# shellcheck source=checks.sh
. "$(dirname "$0")/checks.sh"
not_same() { ! cmp -s "$1" "$2"; }

"$taut" --help >"$tmp/help" 2>&1; rc=$?
check "taut --help exits 0" status_is $rc 0
check "taut --help lists run" contains "$tmp/help" "run"
"$taut" run --help >"$tmp/runhelp" 2>&1; rc=$?
check "taut run --help exits 0" status_is $rc 0
for flag in --out --steps --every --no-frames --quiet --export; do
  check "taut run --help documents $flag" contains "$tmp/runhelp" "$flag"
done

"$taut" >"$tmp/none" 2>&1; rc=$?
check "no subcommand exits 2" status_is $rc 2
"$taut" run "$src/assets/scenes/hanging_cloth.lua" --out "$tmp/x" --steps -3 >"$tmp/err" 2>&1; rc=$?
check "a bad flag value exits 2" status_is $rc 2
"$taut" run "$tmp/missing.lua" --out "$tmp/x" >"$tmp/err" 2>&1; rc=$?
check "a missing scene exits 2" status_is $rc 2
check "a missing scene is named" contains "$tmp/err" "missing.lua"

bad="$src/tests/scripting/scenes/syntax_error.lua"
"$taut" run "$bad" --out "$tmp/bad" >"$tmp/err" 2>&1; rc=$?
check "a syntax error exits 2" status_is $rc 2
check "a syntax error names file:line" contains "$tmp/err" "syntax_error.lua:5:"
check "a bad scene writes no report" test ! -e "$tmp/bad/report.json"

printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {2, 2} } } },\n  render = false }\n' >"$tmp/tiny.lua"
"$taut" run "$tmp/tiny.lua" --out "$tmp/tiny" --steps 2 -q >"$tmp/out" 2>&1; rc=$?
check "a scene without images runs" status_is $rc 0
check "... and writes a report" test -s "$tmp/tiny/report.json"
check "... and no frames directory" test ! -e "$tmp/tiny/frames"

# --export: meshes on the frame schedule (frame 0, then every render.every steps), even without images
printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {4, 4} } } },\n  pins = { { name = "p", mesh = "s", vertices = {0, 4} } },\n  render = { every = 1 } }\n' >"$tmp/exp.lua"
"$taut" run "$tmp/exp.lua" --out "$tmp/exp" --steps 2 --no-frames --export obj -q >"$tmp/err" 2>&1; rc=$?
check "--export obj runs" status_is $rc 0
check "... writes meshes 0000..0002 and no frames" test -s "$tmp/exp/meshes/0002.obj" -a ! -e "$tmp/exp/meshes/0003.obj" -a ! -e "$tmp/exp/frames"
check "... 25 vertices and 32 triangles per file" test "$(grep -c '^v ' "$tmp/exp/meshes/0001.obj")" -eq 25 -a "$(grep -c '^f ' "$tmp/exp/meshes/0001.obj")" -eq 32
check "... named after the mesh" contains "$tmp/exp/meshes/0000.obj" "^o s$"
miny() { awk '$1 == "v" && (m == "" || $3 < m) { m = $3 } END { print m }' "$1"; }
check "... the cloth falls between frames" awk -v a="$(miny "$tmp/exp/meshes/0000.obj")" -v b="$(miny "$tmp/exp/meshes/0002.obj")" 'BEGIN { exit !(b < a) }'
check "... and the report counts them" contains "$tmp/exp/report.json" '"meshes_exported": 3'
"$taut" run "$tmp/exp.lua" --out "$tmp/exp" --steps 0 --no-frames --export ply -q >"$tmp/err" 2>&1; rc=$?
check "--export ply runs" status_is $rc 0
check "... one PLY for zero steps, stale OBJs removed" test -s "$tmp/exp/meshes/0000.ply" -a ! -e "$tmp/exp/meshes/0001.obj"
check "... with a PLY header" contains "$tmp/exp/meshes/0000.ply" "^element vertex 25$"
"$taut" run "$tmp/exp.lua" --out "$tmp/exp" --export stl >"$tmp/err" 2>&1; rc=$?
check "--export stl exits 2" status_is $rc 2

"$taut" run "$src/assets/scenes/drape_bar.lua" --out "$tmp/bar" --steps 0 --no-frames --export obj -q >"$tmp/err" 2>&1; rc=$?
check "a solid exports its boundary" status_is $rc 0
check "... 354 of its 525 vertices, 704 faces" test "$(grep -c '^v ' "$tmp/bar/meshes/0000.obj")" -eq 354 -a "$(grep -c '^f ' "$tmp/bar/meshes/0000.obj")" -eq 704

# a file mesh (the export above read back), relative to the scene's directory
mkdir -p "$tmp/fm/meshes" && cp "$tmp/exp/meshes/0000.ply" "$tmp/fm/meshes/sheet.ply"
printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", file = "meshes/sheet.ply", translate = {0, 1, 0} } },\n  pins = { { name = "p", mesh = "s", where = function(x, y, z) return y > 1.49 end } },\n  render = false }\n' >"$tmp/fm/scene.lua"
"$taut" run "$tmp/fm/scene.lua" --out "$tmp/fm/out" --steps 2 --export obj -q >"$tmp/err" 2>&1; rc=$?
check "a file mesh scene runs" status_is $rc 0
check "... and exports its 25 vertices" test "$(grep -c '^v ' "$tmp/fm/out/meshes/0002.obj")" -eq 25
printf 'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n' >"$tmp/fm/meshes/sheet.ply.obj"
sed 's|meshes/sheet.ply|meshes/sheet.ply.obj|' "$tmp/fm/scene.lua" >"$tmp/fm/quad.lua"
"$taut" run "$tmp/fm/quad.lua" --out "$tmp/fm/out2" >"$tmp/err" 2>&1; rc=$?
check "a non-triangle file mesh exits 2" status_is $rc 2
check "... naming scene line, key and mesh file" contains "$tmp/err" "quad.lua:2: meshes\[1\].file: $tmp/fm/meshes/sheet.ply.obj: face 0 has 4 vertices"

printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {2, 2} } } },\n  on_step = function(t, step) while true do end end }\n' >"$tmp/loop.lua"
start=$(date +%s)
"$taut" run "$tmp/loop.lua" --out "$tmp/loop" --steps 2 --no-frames >"$tmp/err" 2>&1; rc=$?
check "a runaway on_step fails the run, exit 1" status_is $rc 1
check "... naming the step and stage" contains "$tmp/err" "step 0, stage on_step: "
check "... within seconds" test $(( $(date +%s) - start )) -lt 20
check "... saying why" contains "$tmp/err" "instruction limit exceeded"

# a pin thrown to 1e300 m: the run fails at that step, exit 1, and still leaves its report
printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {2, 2} } } },\n  pins = { { name = "p", mesh = "s", vertices = {0} } },\n  on_step = function(t, step) if step == 2 then return { p = { translate = {1e300, 0, 0} } } end end,\n  render = false }\n' >"$tmp/blow.lua"
"$taut" run "$tmp/blow.lua" --out "$tmp/blow" --steps 5 >"$tmp/err" 2>&1; rc=$?
check "a failure during the run exits 1" status_is $rc 1
check "... naming the step and stage" contains "$tmp/err" "step 2, stage integrate"
check "... with a report that says so" contains "$tmp/blow/report.json" '"status": "failed"'

out="$tmp/run"
"$taut" run "$src/assets/scenes/hanging_cloth.lua" --out "$out" --steps 8 --every 4 >"$tmp/out" 2>&1; rc=$?
check "hanging_cloth runs" status_is $rc 0
check "... says where the report is" contains "$tmp/out" "report: $out/report.json"
check "... writes frames 0000..0002" test -s "$out/frames/0000.png" -a -s "$out/frames/0002.png" -a ! -e "$out/frames/0003.png"
python3 - "$out/report.json" <<'PY' && r=0 || r=1
import json, sys
r = json.load(open(sys.argv[1]))
assert r["scene"] == "hanging_cloth", r["scene"]
assert len(r["steps"]) == 8
s = r["steps"][3]
assert s["step"] == 3 and abs(s["t"] - 0.04) < 1e-12
for k in ("integrate", "strain", "finish", "measure", "total", "render", "write"):
    assert k in s["wall_s"], k
sl = s["strain_limiting"]
assert sl["solver"] == "ipm" and sl["mode"] == "local" and sl["status"] == "optimal", sl
for k in ("iterations", "rounds", "zones", "max_violation", "flipped", "objective", "zone_elements", "at_limit"):
    assert k in sl, k
assert sl["mode_used"] == "local" and sl["why_global"] == "", sl   # local mode never goes global
assert r["summary"]["strain_limiting"]["steps_not_optimal"] == 0
assert r["summary"]["strain_limiting"]["global_steps"] == 0
for k in ("max_sigma", "min_sigma", "max_violation", "flipped"):
    assert k in s["strain"], k
assert "render" not in r["steps"][2]["wall_s"]   # frames only every 4th step
assert "collisions" not in s                     # the scene has none
assert r["summary"]["status"] == "ok" and r["summary"]["frames"] == 3
# times as the steps define them, without float noise (3 * 0.01 is 0.03, not 0.030000000000000002)
assert [st["t"] for st in r["steps"]] == [0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08], [st["t"] for st in r["steps"]]
assert r["summary"]["simulated_s"] == 0.08
assert "energy_change_J" in sl
# the Newton settings that applied, defaults included (the scene sets none)
n = r["newton"]
assert n == {"max_iterations": 50, "tolerance": 1e-3, "decrease_tolerance": 1e-7, "exact_hessian": True,
             "reuse_factor": False, "extrapolate": True}, n
assert "extrapolations" in s["newton"], s["newton"]
PY
check "... and a report of the documented form" status_is $r 0
version=$("$taut" --version | sed 's/^taut //')
python3 - "$out/report.json" "$version" "$out" <<'PY' && r=0 || r=1
import json, re, sys
p = json.load(open(sys.argv[1]))["provenance"]
assert p["tool"] == "taut" and p["version"] == sys.argv[2] and p["version"].startswith("0."), p
assert p["command"].startswith("taut run ") and p["command"].endswith("--steps 8 --every 4"), p["command"]
assert "--out " + sys.argv[3] in p["command"], p["command"]
assert isinstance(p["threads"], int) and p["threads"] >= 1
assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", p["date"]), p["date"]
assert p["machine"]["host"] and p["machine"]["cpu"] and p["machine"]["hardware_threads"] >= 1, p["machine"]
assert "llvmpipe" in p["renderer"] or "OpenGL" in p["renderer"], p["renderer"]   # frames were made
PY
check "... with its provenance: version (as --version says), command, threads, date, machine, renderer" status_is $r 0

"$taut" run "$src/assets/scenes/hanging_cloth.lua" --out "$tmp/sheet" --steps 8 --every 4 --contact-sheet -q >/dev/null 2>&1; rc=$?
check "--contact-sheet runs" status_is $rc 0
python3 - "$tmp/sheet" <<'PY' && r=0 || r=1
import json, os, struct, sys
d = sys.argv[1]
cs = json.load(open(os.path.join(d, "report.json")))["summary"]["contact_sheet"]
assert cs["file"] == "contact_sheet.png" and cs["frames"] == [0, 1, 2] and cs["columns"] == 2, cs
png = open(os.path.join(d, "contact_sheet.png"), "rb").read(24)
w, h = struct.unpack(">II", png[16:24])
assert png[:8] == b"\x89PNG\r\n\x1a\n" and w == 2 * 320 + 3 * 4 and h == 2 * 180 + 3 * 4, (w, h)
PY
check "... writes a 2x2 sheet of frames 0..2, listed in the report" status_is $r 0

"$taut" run "$src/assets/scenes/hanging_cloth.lua" --out "$out" --steps 2 --no-frames -q >/dev/null 2>&1
check "a rerun without frames removes nothing it did not write" test -e "$out/frames/0000.png"
python3 -c 'import json, sys; assert json.load(open(sys.argv[1]))["provenance"]["renderer"] is None' "$out/report.json"
check "... and its provenance names no renderer (no GL context was made)" status_is $? 0
# OpenMP's idle threads sleep unless the environment says otherwise (provenance.hpp: spinning
# threads made two threads 1.8 times slower than one beside another process)
env -u OMP_WAIT_POLICY "$taut" run "$src/assets/scenes/hanging_cloth.lua" --out "$tmp/wp" --steps 1 --no-frames -q >/dev/null 2>&1
python3 -c 'import json, sys; assert json.load(open(sys.argv[1]))["provenance"]["omp_wait_policy"] == "passive"' "$tmp/wp/report.json"
check "OpenMP threads wait passively by default, and the provenance says so" status_is $? 0
OMP_WAIT_POLICY=ACTIVE "$taut" run "$src/assets/scenes/hanging_cloth.lua" --out "$tmp/wp" --steps 1 --no-frames -q >/dev/null 2>&1
python3 -c 'import json, sys; assert json.load(open(sys.argv[1]))["provenance"]["omp_wait_policy"] == "active"' "$tmp/wp/report.json"
check "... and OMP_WAIT_POLICY in the environment is kept" status_is $? 0
"$taut" run "$src/assets/scenes/hanging_cloth.lua" --out "$out" --steps 4 --every 4 -q >/dev/null 2>&1
check "a rerun with frames clears stale frames" test -e "$out/frames/0001.png" -a ! -e "$out/frames/0002.png"

# the complete example of docs/scenes.md is a working scene
awk '/^```lua$/{on=1; next} /^```$/{on=0} on' "$src/docs/scenes.md" >"$tmp/doc_example.lua"
"$taut" run "$tmp/doc_example.lua" --out "$tmp/doc" --steps 3 --every 3 -q >"$tmp/err" 2>&1; rc=$?
check "the docs/scenes.md example runs" status_is $rc 0
check "... and renders" test -s "$tmp/doc/frames/0001.png"

# strain limiting: bad settings are bad input, pins that tear the cloth are a failure of the run
printf 'return { dt = 0.01, materials = { c = { kind = "cloth", strain_limits = {0.9, 1.1},\n  strain_limiting = { solver = "mosek" } } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {2, 2} } } }, render = false }\n' >"$tmp/badsolver.lua"
"$taut" run "$tmp/badsolver.lua" --out "$tmp/bs" --steps 1 >"$tmp/err" 2>&1; rc=$?
check "an unknown strain solver exits 2" status_is $rc 2
check "... naming file, line and key" contains "$tmp/err" "badsolver.lua:2: materials.c.strain_limiting.solver: expected"
printf 'return { dt = 0.01, materials = { c = { kind = "cloth", strain_limits = {0.95, 1.05} } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {4, 4} } } },\n  pins = { { name = "a", mesh = "s", vertices = {0} }, { name = "b", mesh = "s", vertices = {24} } },\n  on_step = function(t, step) if step >= 1 then return { b = { translate = {1, 1, 0} } } end end,\n  render = false }\n' >"$tmp/tear.lua"
"$taut" run "$tmp/tear.lua" --out "$tmp/tear" --steps 3 >"$tmp/err" 2>&1; rc=$?
check "pins beyond the strain limits exit 1" status_is $rc 1
check "... naming the step, the stage and infeasibility" contains "$tmp/err" "step 1, stage strain: mesh 's': ipm infeasible"
check "... and the pins, the distance asked for and the most the limits allow" contains "$tmp/err" "pin 'b' (vertex 24) and pin 'a' (vertex 0) are asked to be 2.828 m apart; the strain limits allow at most 1.485 m (s_max 1.05 times their 1.414 m along the rest mesh)"
check "... with a report that says so" contains "$tmp/tear/report.json" '"status": "failed"'

printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {2, 2} } } },\n  glue = { { mesh = "s", vertices = {0, 8}, normal = {1, 0, 0}, range = {-1, -0.9} } }, render = false }\n' >"$tmp/glue_nolimits.lua"
"$taut" run "$tmp/glue_nolimits.lua" --out "$tmp/gl" --steps 1 >"$tmp/err" 2>&1; rc=$?
check "glue without strain limits exits 2" status_is $rc 2
check "... saying why, with file and line" contains "$tmp/err" "glue_nolimits.lua:3: glue\[1\]: glue is enforced by the strain projection"
sed 's/kind = "cloth" }/kind = "cloth", strain_limits = {0.9, 1.1} }/' "$tmp/glue_nolimits.lua" >"$tmp/glue.lua"
"$taut" run "$tmp/glue.lua" --out "$tmp/gl" --steps 3 -q >"$tmp/err" 2>&1; rc=$?
check "a glued strain-limited sheet runs" status_is $rc 0

# a guarantee that breaks: narain (the baseline, which promises nothing) on a soft sheet at tight
# limits, in one pass per step (split finer, it holds them), finishes degraded, exit 3, one warning
# line per such step, and never says optimal
printf 'return { dt = 0.01, materials = { c = { kind = "cloth", stretch = 5, strain_limits = {0.99, 1.01},\n  strain_limiting = { solver = "narain" } } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {8, 8}, plane = "xz" } } },\n  pins = { { name = "p", mesh = "s", vertices = {72, 80} } }, substeps = false, render = false }\n' >"$tmp/loose.lua"
"$taut" run "$tmp/loose.lua" --out "$tmp/loose" --steps 12 -q >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a run whose steps break a guarantee exits 3" status_is $rc 3
check "... with a warning naming step, guarantee, worst value and element" grep -q "^taut: warning: step [0-9]*: strain limits: max violation [0-9.e-]* (mesh 's' triangle [0-9]*, sigma" "$tmp/err"
/usr/bin/python3 - "$tmp/loose/report.json" "$tmp/err" <<'PY'; r=$?
import json, sys
j = json.load(open(sys.argv[1]))
bad = [s for s in j["steps"] if not s["verdict"]["held"]]
assert bad and j["summary"]["status"] == "degraded", j["summary"]
assert j["summary"]["verdicts"]["degraded"] == len(bad) and j["summary"]["verdicts"]["strain_broken"] == len(bad)
warnings = [l for l in open(sys.argv[2]) if l.startswith("taut: warning: step")]
assert len(warnings) == len(bad), (len(warnings), len(bad))
for s in bad:
    assert not s["verdict"]["strain"] and s["verdict"]["worst"][0]["mesh"] == "s", s["verdict"]
    assert s["strain_limiting"]["status"] != "optimal", s["strain_limiting"]
PY
check "... and a report whose verdicts and summary say so" status_is $r 0
"$taut" run "$tmp/loose.lua" --out "$tmp/loose2" --steps 12 --strict -q >"$tmp/out" 2>"$tmp/err"; rc=$?
check "--strict fails at the first broken guarantee, exit 1" status_is $rc 1
check "... naming the step, stage and element" grep -q "step [0-9]*, stage strain: strain limits: max violation .*(mesh 's' triangle [0-9]*.*(strict)" "$tmp/err"
check "... with a failed report" contains "$tmp/loose2/report.json" '"status": "failed"'
# the shipped forced twist: every step holds (step 6 in substeps) until the limits truly cannot
# hold, then a clean stop naming the pins and the distances
"$taut" run "$src/assets/scenes/stability/twist_half_turn.lua" --out "$tmp/twist" --no-frames -q >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a half turn of a sheet's edge stops cleanly, exit 1" status_is $rc 1
check "... at step 7: the turned corners asked further apart than the limits allow" grep -q "step 7, stage strain: mesh 'sheet': ipm infeasible: pin 'held' (vertex 210) and pin 'turned' (vertex 230) are asked to be 1.107 m apart; the strain limits allow at most 1.1 m" "$tmp/err"
/usr/bin/python3 -c 'import json, sys; j = json.load(open(sys.argv[1])); s = j["steps"]; assert len(s) == 8 and all(x["verdict"]["held"] for x in s[:7]), [(x["step"], x.get("substeps"), x["verdict"]["held"]) for x in s]' "$tmp/twist/report.json"; r=$?
check "... after 7 steps that each held every guarantee" status_is $r 0
/usr/bin/python3 -c 'import json, sys; j = json.load(open(sys.argv[1])); f = j["steps"][-1]; s = j["summary"]; assert f["step"] == 7 and f["failed"] and f["stage"] == "strain" and "infeasible" in f["error"] and not f["verdict"]["held"], f; assert s["status"] == "failed" and s["steps"] == 7 and s["strain_limiting"]["steps_not_optimal"] == 1, s' "$tmp/twist/report.json"; r=$?
check "... the report holds the failing step (stage, error, verdict) and counts it not optimal" status_is $r 0
check "... and says on stderr where the report is" contains "$tmp/err" "report (status failed): $tmp/twist/report.json"

sed 's/    every = 4,/    every = 4, solver_plot = true,/' "$src/assets/scenes/hanging_cloth.lua" >"$tmp/hc_plot.lua"
"$taut" run "$tmp/hc_plot.lua" --out "$tmp/hcp" --steps 16 --every 16 -q >/dev/null 2>&1; rc=$?
check "render.solver_plot runs" status_is $rc 0
"$taut" run "$src/assets/scenes/hanging_cloth.lua" --out "$tmp/hcn" --steps 16 --every 16 -q >/dev/null 2>&1
check "... and draws something the default overlay does not" test -s "$tmp/hcp/frames/0001.png" -a -n "$(cmp "$tmp/hcp/frames/0001.png" "$tmp/hcn/frames/0001.png")"

# the strain benchmark's pipeline on small meshes
env -u OMP_WAIT_POLICY -u TAUT_OMP_WAIT_POLICY "$taut" bench strain --out "$tmp/bench" --quick >"$tmp/out" 2>"$tmp/err"; rc=$?
check "taut bench strain --quick exits 0" status_is $rc 0
# (SDPA, the baseline, is slower with passive waiting: bench strain waits actively, provenance.hpp)
python3 -c 'import json, sys; assert json.load(open(sys.argv[1]))["provenance"]["omp_wait_policy"] == "active"' "$tmp/bench/bench.json"
check "... and its OpenMP threads wait actively, as its provenance says" status_is $? 0
python3 - "$tmp/bench" <<'PY' && r=0 || r=1
import json, os, sys
d = sys.argv[1]
b = json.load(open(os.path.join(d, "bench.json")))
assert b["provenance"]["tool"] == "taut" and b["provenance"]["command"].startswith("taut bench "), b["provenance"]
assert b["bench"] == "strain"
names = [c["case"] for c in b["cases"]]
for n in ("fig4_099", "fig4_090", "fig2", "fig6", "three_solvers"):
    assert n in names, n
for c in b["cases"]:
    assert c["elements"] > 0 and len(c["limits"]) == 2
    for res in c["results"]:
        for k in ("solver", "status", "wall_s", "iterations", "max_violation", "flipped", "objective", "trace_csv"):
            assert k in res, k
        assert os.path.getsize(os.path.join(d, res["trace_csv"])) > 0
        if res["solver"] in ("ipm", "sdpa"):
            assert res["status"] == "optimal" and res["max_violation"] <= 1e-6 and res["flipped"] == 0, res
    assert os.path.getsize(os.path.join(d, "plots", c["case"] + ".png")) > 0
    # independent references (issue 19): recorded, usable, and never a solver's own where SDPA's exists
    refs = {r["solver"]: r for r in c["references"]}
    assert refs["ipm"]["usable"] and refs["sdpa"]["usable"], refs
    for r in refs.values():
        assert r["certified_gap"] > 0 and r["objective"] > 0, r
    for res in c["results"]:
        assert res["reference"] == ("ipm" if res["solver"] == "sdpa" else "sdpa"), res
        assert not res["reference_is_own_solver"]
        assert res["rel_gap"] >= res["rel_gap_floor"] > 0, res
        if res["label"] == "ipm":  # at its default 1e-8 ipm meets the limits and SDPA's objective
            assert res["rel_gap"] <= max(1e-6, res["rel_gap_floor"]), res
        # the defaults' own last convex problem, solved again by the other solver: the solver's
        # accuracy apart from its rounds' path, certified by that solve
        own = res["own_problem"]
        if res["label"] in ("ipm", "sdpa"):
            assert own["reference"] == ("ipm" if res["solver"] == "sdpa" else "sdpa"), res
            assert own["status"] == "optimal" and not own["reference_is_own_solver"], res
            assert own["certified_gap"] <= own["rel_gap"] <= 1e-6, res
        else:
            assert own is None, res
    # the settings sweep and its Pareto front (issue 19); the scale_ cases run ipm alone
    labels = [r["label"] for r in c["results"]]
    if not c["case"].startswith("scale_"):
        for l in ("ipm_tol1e-04", "ipm_tol1e-06", "narain_300"):
            assert l in labels, (c["case"], labels)
    assert c["pareto_front"] and all(l in labels for l in c["pareto_front"]), c["pareto_front"]
    assert isinstance(c["default_on_front"], bool)
    assert os.path.getsize(os.path.join(d, "plots", c["case"] + "_pareto.png")) > 0
three = [c for c in b["cases"] if c["case"] == "three_solvers"][0]
# SDPA's curve from capped runs: caps 1, 2, 3, 4, 6, ... ending at the first optimal run
caps = three["sdpa_capped"]["points"]
assert [q["cap"] for q in caps][:4] == [1, 2, 3, 4] and caps[-1]["status"] == "optimal", caps
assert all(b["cap"] > a["cap"] for a, b in zip(caps, caps[1:])), caps
# one frame round: both references solve the same convex problem and agree to SDPA's accuracy
assert three["reference_agreement"] <= 1e-7, three["reference_agreement"]
assert three["sdpa_over_ipm_to_accuracy"] > 1, three
obj = {r["solver"]: r["objective"] for r in three["results"] if r["solver"] != "narain"}
assert abs(obj["ipm"] - obj["sdpa"]) <= 1e-6 * obj["sdpa"], obj
assert b["scaling"]["exponent"] > 0
# the dynamic cases (issue 18): each mode stepped, within the limits, a plot per case
dyn = {c["case"]: c for c in b["dynamic"]}
for n in ("dynamic_tight", "dynamic_large", "dynamic_heavy", "dynamic_hanging_cloth"):
    c = dyn[n]
    assert [r["mode"] for r in c["runs"]] == ["local", "global", "auto"], c
    for r in c["runs"]:
        assert r["steps_run"] == c["steps"] and not r["stopped"], r
        assert r["max_violation"] <= 1e-6 and r["flipped"] == 0, r
        assert os.path.getsize(os.path.join(d, r["trace_csv"])) > 0 and os.path.exists(r["scene"])
    assert c["auto_over_best"] > 0
    assert os.path.getsize(os.path.join(d, "plots", n + ".png")) > 0
PY
check "... and bench.json, traces and plots of the documented form" status_is $r 0
"$taut" bench strain --out "$tmp/bench_bad" --case dynamic_nothing >/dev/null 2>"$tmp/err"; rc=$?
check "taut bench strain --case with an unknown name exits 2" status_is $rc 2
check "... naming the dynamic cases among the known ones" contains "$tmp/err" "dynamic_tight"

# the collision benchmark (docs/bench.md): its help, bad input, then the pipeline on few steps
"$taut" bench collision --help >"$tmp/bchelp" 2>&1; rc=$?
check "taut bench collision --help exits 0" status_is $rc 0
for flag in --out --quick --scene --scenes-dir --steps --no-plots --threads; do
  check "taut bench collision --help documents $flag" contains "$tmp/bchelp" "$flag"
done
"$taut" bench collision --out "$tmp/bc_bad" --scenes-dir "$tmp/noscenes" --scene ball_hits_cloth >"$tmp/err" 2>&1; rc=$?
check "bench collision with a missing scene exits 2" status_is $rc 2
check "... naming the path" contains "$tmp/err" "$tmp/noscenes/ball_hits_cloth.lua"
"$taut" bench collision --out "$tmp/bc_bad" --scene "$tmp/tiny.lua" --steps 1 >"$tmp/err" 2>&1; rc=$?
check "bench collision of a scene without collisions exits 2" status_is $rc 2
check "... naming the scene" contains "$tmp/err" "tiny.*has no collisions"
"$taut" bench collision --out "$tmp/bc_bad" --scene ball_hits_cloth --scene "$src/assets/scenes/ball_hits_cloth.lua" >"$tmp/err" 2>&1; rc=$?
check "bench collision of one scene twice exits 2" status_is $rc 2
# the stability matrix (docs/bench.md): bad input, then two quick cells, one that must finish
# holding every guarantee and one whose right outcome is a clean stop naming the pins
"$taut" bench stability --out "$tmp/bs_bad" --case nope >"$tmp/out" 2>"$tmp/err"; rc=$?
check "bench stability with an unknown case exits 2" status_is $rc 2
check "... listing the cases" contains "$tmp/err" "unknown --case nope; the cases are: stretch_1 "
# --no-timing-rules: ctest runs this beside other tests, where a substep's time says nothing
"$taut" bench stability --out "$tmp/bs" --quick --no-timing-rules --case stretch_500 --case pins_pulled_apart >"$tmp/out" 2>"$tmp/err"; rc=$?
check "taut bench stability --quick on two cells exits 0" status_is $rc 0
python3 - "$tmp/bs" <<'PY' && r=0 || r=1
import json, os, sys
d = sys.argv[1]
b = json.load(open(os.path.join(d, "stability.json")))
assert b["provenance"]["tool"] == "taut" and b["provenance"]["command"].startswith("taut bench "), b["provenance"]
assert b["bench"] == "stability" and b["pass"] and "bench stability" in b["command"], b
assert b["timing_rules"] is False, b
keys = ("case", "scene", "steps", "pass", "nonfinite", "max_violation", "flipped", "remaining", "energy_growth",
        "substeps_max", "degraded_steps", "wall_s", "max_step_s", "message")
cells = {c["case"]: c for c in b["cells"]}
assert sorted(cells) == ["pins_pulled_apart", "stretch_500"], sorted(cells)
for c in b["cells"]:
    for k in keys:
        assert k in c, k
    assert c["pass"] and not c["nonfinite"] and c["degraded_steps"] == 0, c
    assert os.path.isfile(c["scene"]), c
s = cells["stretch_500"]
assert s["steps_run"] == s["steps"] == 10 and s["energy_growth"] is not None and s["energy_growth"] <= 1e-3, s
p = cells["pins_pulled_apart"]
assert p["steps_run"] < p["steps"] and p["energy_growth"] is None, p
assert "stopped as expected" in p["message"] and "pin 'top'" in p["message"] and "pin 'left'" in p["message"], p
assert os.path.getsize(os.path.join(d, "stability.png")) > 0
assert "| stretch_500 | 10/10 | pass |" in open(os.path.join(d, "stability.md")).read()
PY
check "... and stability.json, stability.md and stability.png of the documented form" status_is $r 0
"$taut" run "$tmp/bs/scenes/stretch_500.lua" --out "$tmp/bs_run" --no-frames --quiet; rc=$?
check "... whose cell scenes 'taut run' runs as they are" status_is $rc 0

# a small sheet dropped onto a resting ball: contacts within a few steps, in well under a second
printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { size = {0.2, 0.2}, resolution = {4, 4}, center = {0, 0.153, 0}, plane = "xz" } } },\n  obstacles = { { name = "ball", sphere = { radius = 0.15 }, position = {0, 0, 0} } },\n  collisions = { thickness = 2e-3 }, render = false }\n' >"$tmp/drop.lua"
"$taut" bench collision --out "$tmp/bc" --scene ball_hits_cloth --scene "$tmp/drop.lua" --steps 3 --quick >"$tmp/out" 2>"$tmp/err"; rc=$?
check "taut bench collision --steps 3 exits 0" status_is $rc 0
check "... printing a table" contains "$tmp/out" "ball_hits_cloth *iiz"
check "... and progress on stderr" contains "$tmp/err" "ball_hits_cloth sdp: step 3/3"
python3 - "$tmp/bc" <<'PY' && r=0 || r=1
import csv, json, os, sys
d = sys.argv[1]
b = json.load(open(os.path.join(d, "bench.json")))
assert b["provenance"]["tool"] == "taut" and b["provenance"]["command"].startswith("taut bench "), b["provenance"]
assert b["bench"] == "collision" and b["machine"] and "bench collision" in b["command"], b
keys = ("scene", "response", "steps", "triangles", "completed", "error", "failed_step", "steps_with_contacts",
        "iterations_per_step", "time_per_iteration_s", "collision_s_per_step", "collision_s_per_step_median",
        "collision_s_per_step_with_contacts", "collision_s_per_step_with_contacts_median", "ccd_s_per_step",
        "response_s_per_step", "remaining_total", "remaining_max", "failsafe_steps", "max_flipped",
        "max_strain_violation", "solver_iterations_per_step", "steps_held", "all_held", "alternations_per_step",
        "wall_s", "trace_csv", "passes_csv")
runs = {(r["scene"], r["response"]): r for r in b["runs"]}
assert sorted(runs) == [(s, p) for s in ("ball_hits_cloth", "drop") for p in ("iiz", "iiz+sl", "sdp")], sorted(runs)
for r in b["runs"]:
    for k in keys:
        assert k in r, k
    assert r["completed"] and r["error"] is None and r["steps"] == 3, r
    assert r["collision_s_per_step"] > 0 and r["wall_s"] > 0, r
    rows = list(csv.DictReader(open(os.path.join(d, r["trace_csv"]))))
    assert len(rows) == 3 and list(rows[0]) == ["step", "detected", "iterations", "remaining", "zones", "failsafe",
                                                "solver_iterations", "ccd_s", "response_s", "flipped", "held",
                                                "alternations"], rows
    assert r["steps_with_contacts"] == sum(int(x["detected"]) > 0 for x in rows), r
    assert r["steps_held"] == sum(int(x["held"]) for x in rows), r
    assert r["all_held"] == (r["steps_held"] == 3), r
    assert r["response"] == "iiz+sl" or all(int(x["alternations"]) == 0 for x in rows), r
    passes = list(csv.DictReader(open(os.path.join(d, r["passes_csv"]))))
    assert passes and list(passes[0]) == ["step", "pass", "t_s", "contacts", "violation", "flipped", "check"], passes
    for x in rows:  # each step's passes end with the independent check, which found what remained
        mine = [p for p in passes if p["step"] == x["step"]]
        assert mine and mine[-1]["check"] == "1" and mine[-1]["contacts"] == x["remaining"], (x, mine)
assert runs[("ball_hits_cloth", "sdp")]["triangles"] == 8192
drop = runs[("drop", "sdp")]
assert drop["steps_with_contacts"] > 0 and drop["iterations_per_step"] >= 1 and drop["time_per_iteration_s"] > 0, drop
assert [c["scene"] for c in b["comparison"]] == ["ball_hits_cloth", "drop"], b["comparison"]
assert os.path.basename(runs[("drop", "iiz+sl")]["trace_csv"]) == "drop_iiz_sl.csv", runs[("drop", "iiz+sl")]
for c in b["comparison"]:
    assert c["both_completed"] and c["speedup"] > 0, c
    sl = c["iiz_sl"]
    assert sl["both_completed"] and sl["speedup"] > 0, c
    assert sl["same_guarantees"] == (runs[(c["scene"], "sdp")]["all_held"] and runs[(c["scene"], "iiz+sl")]["all_held"]), c
assert b["comparison"][1]["iterations_ratio"] > 0, b["comparison"]
for s in ("ball_hits_cloth", "drop"):
    assert os.path.getsize(os.path.join(d, "plots", s + ".png")) > 0, s
    assert os.path.getsize(os.path.join(d, "plots", s + "_passes.png")) > 0, s
PY
check "... and bench.json, traces and plots of the documented form" status_is $r 0

# a run that fails mid-way is recorded; a failed sdp run makes the exit status 1
sed 's/render = false }/render = false,\n  on_step = function(t, step) if step == 2 then error("boom") end end }/' "$tmp/drop.lua" >"$tmp/boom.lua"
"$taut" bench collision --out "$tmp/bcf" --scene "$tmp/boom.lua" --steps 4 --no-plots >"$tmp/out" 2>"$tmp/err"; rc=$?
check "bench collision with a failing sdp run exits 1" status_is $rc 1
python3 - "$tmp/bcf/bench.json" <<'PY' && r=0 || r=1
import json, sys
b = json.load(open(sys.argv[1]))
assert [r["response"] for r in b["runs"]] == ["sdp", "iiz", "iiz+sl"], b["runs"]
for r in b["runs"]:
    assert not r["completed"] and "boom" in r["error"] and r["failed_step"] == 2 and r["steps"] == 2, r
assert b["comparison"][0]["both_completed"] is False and b["comparison"][0]["speedup"] is None, b["comparison"]
PY
check "... recording every run's error and step" status_is $r 0
"$taut" bench collision --out "$tmp/bcr" --scene "$tmp/drop.lua" --steps 2 --no-plots --response iiz+sl --response sdp >"$tmp/out" 2>"$tmp/err"; rc=$?
check "bench collision --response runs only those responses" status_is $rc 0
python3 -c 'import json,sys; b=json.load(open(sys.argv[1])); assert [r["response"] for r in b["runs"]] == ["sdp", "iiz+sl"] and b["responses"] == ["sdp", "iiz+sl"], b["runs"]; assert "speedup" not in b["comparison"][0] and "iiz_sl" in b["comparison"][0], b["comparison"]' "$tmp/bcr/bench.json" && r=0 || r=1
check "... in the fixed order, with the iiz+sl comparison alone" status_is $r 0
"$taut" bench collision --out "$tmp/bcx" --scene "$tmp/drop.lua" --response lcp >"$tmp/out" 2>"$tmp/err"; rc=$?
check "bench collision --response lcp exits 2" status_is $rc 2
check "... naming what it takes" contains "$tmp/err" "--response must be one of \"sdp\", \"iiz\" or \"iiz+sl\", got 'lcp'"

# taut snapshot: references written by --update match, a changed one fails with a diff
"$taut" snapshot --help >"$tmp/snaphelp" 2>&1; rc=$?
check "taut snapshot --help exits 0" status_is $rc 0
for flag in --ref --update --out --steps --every --tolerance --threshold; do
  check "taut snapshot --help documents $flag" contains "$tmp/snaphelp" "$flag"
done
printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {4, 4} } } },\n  pins = { { name = "p", mesh = "s", vertices = {0, 4} } },\n  render = { every = 2, width = 160, height = 120, overlay = false } }\n' >"$tmp/snap.lua"
sed 's/overlay = false/overlay = false, wireframe = true/' "$tmp/snap.lua" >"$tmp/snap_wire.lua"
"$taut" snapshot "$tmp/missing.lua" --ref "$tmp/ref" >"$tmp/err" 2>&1; rc=$?
check "snapshot of a missing scene exits 2" status_is $rc 2
"$taut" snapshot "$tmp/snap.lua" --ref "$tmp/ref" --tolerance 2 >"$tmp/err" 2>&1; rc=$?
check "snapshot with a bad tolerance exits 2" status_is $rc 2
"$taut" snapshot "$tmp/snap.lua" --ref "$tmp/ref" --out "$tmp/snapout" --steps 4 >"$tmp/out" 2>&1; rc=$?
check "snapshot without references exits 1" status_is $rc 1
check "... naming the missing file" contains "$tmp/out" "missing reference $tmp/ref/0000.png"
check "... and suggesting --update" contains "$tmp/out" "update"
"$taut" snapshot "$tmp/snap.lua" --ref "$tmp/ref" --steps 4 --update >"$tmp/out" 2>&1; rc=$?
check "snapshot --update exits 0" status_is $rc 0
check "... and writes references 0000..0002" test -s "$tmp/ref/0000.png" -a -s "$tmp/ref/0002.png" -a ! -e "$tmp/ref/0003.png"
"$taut" snapshot "$tmp/snap.lua" --ref "$tmp/ref" --out "$tmp/snapout" --steps 4 >"$tmp/out" 2>&1; rc=$?
check "snapshot against fresh references exits 0" status_is $rc 0
check "... leaving no diffs" test ! -e "$tmp/snapout/0000_diff.png"
"$taut" snapshot "$tmp/snap_wire.lua" --ref "$tmp/ref_wire" --steps 4 --update >/dev/null 2>&1
cp "$tmp/ref_wire/0001.png" "$tmp/ref/0001.png"
"$taut" snapshot "$tmp/snap.lua" --ref "$tmp/ref" --out "$tmp/snapout" --steps 4 >"$tmp/out" 2>&1; rc=$?
check "snapshot against a changed reference exits 1" status_is $rc 1
check "... naming the frame and its fraction" grep -q "0001.png FAIL: .*% of pixels differ" "$tmp/out"
check "... writing the actual frame and the diff" test -s "$tmp/snapout/0001.png" -a -s "$tmp/snapout/0001_diff.png"
check "... and nothing for matching frames" test ! -e "$tmp/snapout/0000_diff.png"
"$taut" snapshot "$tmp/snap.lua" --ref "$tmp/ref" --out "$tmp/snapout" --steps 2 >"$tmp/out" 2>&1; rc=$?
check "snapshot with fewer frames than references exits 1" status_is $rc 1
check "... naming the extra reference" contains "$tmp/out" "reference $tmp/ref/0002.png has no frame"

# the render benchmark's pipeline on a small frame
"$taut" bench render --out "$tmp/brender" --frames 2 --width 160 --height 120 --triangles 200 >"$tmp/out" 2>&1; rc=$?
check "taut bench render exits 0" status_is $rc 0
python3 - "$tmp/brender" <<'PY' && r=0 || r=1
import json, os, sys
b = json.load(open(os.path.join(sys.argv[1], "bench.json")))
assert b["provenance"]["tool"] == "taut" and b["provenance"]["command"].startswith("taut bench "), b["provenance"]
assert b["bench"] == "render" and b["width"] == 160 and b["frames"] == 2, b
assert 150 <= b["triangles"] <= 250, b["triangles"]
assert 0 < b["render_s"]["min"] <= b["render_s"]["median"] <= b["render_s"]["max"], b
assert os.path.getsize(os.path.join(sys.argv[1], "frame.png")) > 0
PY
check "... and bench.json of the documented form" status_is $r 0
# continuous collision detection against the shared labelled queries (a sibling checkout's shared/data)
data="${TAUT_TEST_DATA:-$src/../shared/data}/ccd-queries"
if [ -d "$data" ]; then
  "$taut" ccd-queries "$data" --json >"$tmp/ccd.json" 2>"$tmp/err"; rc=$?
  check "taut ccd-queries on the shared data exits 0" status_is $rc 0
  /usr/bin/python3 - "$tmp/ccd.json" <<'PY' && r=0 || r=1
import json, sys
j = json.load(open(sys.argv[1]))
for part in [j["total"]] + [j["by_kind"][k] for k in ("vertex-face", "edge-edge")]:
    for k in ("queries", "positives", "false_negatives", "false_positives", "false_positive_rate", "ns_per_query",
              "median_ns_per_query"):
        assert k in part, k
    assert part["queries"] > 0 and part["false_negatives"] == 0, part
PY
  check "... with no false negative, in the documented JSON" status_is $r 0
  "$taut" ccd-queries "$data" >"$tmp/out" 2>&1
  check "... and a readable table without --json" contains "$tmp/out" "vertex-face"
else
  echo "note: skipped the ccd-queries check: no $data (set TAUT_TEST_DATA to the folder holding ccd-queries/)"
fi
mkdir -p "$tmp/badq/s/edge-edge"
printf '1,1,0,1,0,1,0\n1,1,0,x,0,1,0\n' >"$tmp/badq/s/edge-edge/q.csv"
"$taut" ccd-queries "$tmp/badq" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a malformed query file exits 2" status_is $rc 2
check "... naming file and line" contains "$tmp/err" "q.csv:2:"
printf '0,1,0,1,0,1,1\n1,1,0,1,0,1,1\n0,1,1,1,0,1,1\n1,1,1,1,0,1,1\n0,1,0,1,0,1,1\n1,1,0,1,0,1,1\n0,1,-1,1,0,1,1\n1,1,-1,1,0,1,1\n' >"$tmp/badq/s/edge-edge/q.csv"
"$taut" ccd-queries "$tmp/badq" --json >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a well-formed query file exits 0" status_is $rc 0
check "... and counts the query" contains "$tmp/out" '"positives": 1'

# taut repl: commands on stdin, one reply line each
"$taut" repl --help >"$tmp/replhelp" 2>&1; rc=$?
check "taut repl --help exits 0" status_is $rc 0
check "... and lists the commands" contains "$tmp/replhelp" "click(label)"
printf 'return { dt = 0.01, materials = { c = { kind = "cloth", strain_limits = {0.95, 1.05} } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {4, 4} } } },\n  pins = { { name = "p", mesh = "s", vertices = {0, 4} } },\n  render = { width = 320, height = 240 } }\n' >"$tmp/repl.lua"
"$taut" repl "$tmp/repl.lua" --out "$tmp/repl" >"$tmp/out" 2>"$tmp/err" <<'LUA'
step(3)
stats()
snapshot("a")
click("Wireframe")
snapshot("b")
step(1 +
set("strain_limits", {0.9, 1.1})
step(1)
set("nope", 1)
click("Nope")
click("sdpa")
step(1)
stats()
quit()
step(1)
LUA
rc=$?
check "taut repl exits 0 after quit()" status_is $rc 0
reply() { sed -n "${1}p" "$tmp/out"; }
check "... one reply per line, none after quit()" test "$(wc -l <"$tmp/out")" -eq 14
/usr/bin/python3 -c 'import json, sys; j = json.loads(sys.argv[1]); assert j["step"] == 3 and j["t"] > 0 and "max_sigma" in j, j' "$(reply 2)"; r=$?
check "... stats() after step(3) is JSON with step 3" status_is $r 0
check "... step, snapshot, click and snapshot say ok" test "$(reply 1)$(reply 3)$(reply 4)$(reply 5)" = "okokokok"
check "... the snapshots exist" test -s "$tmp/repl/a.png" -a -s "$tmp/repl/b.png"
check "... and differ (the click turned the wireframe on)" not_same "$tmp/repl/a.png" "$tmp/repl/b.png"
check "... a syntax error is one error line" grep -q "^error: stdin:6: .*near <eof>" <(reply 6)
check "... and the session goes on: set strain_limits, step" test "$(reply 7)$(reply 8)" = "okok"
check "... an unknown key is named" grep -q "^error: set: unknown key 'nope'; expected one of strain_limits" <(reply 9)
check "... an unknown label lists the labels" grep -q "^error: click: no control 'Nope'; the controls are: Pause, Step, Wireframe, Ground, ipm, sdpa, narain$" <(reply 10)
/usr/bin/python3 -c 'import json, sys; j = json.loads(sys.argv[1]); assert j["step"] == 5 and j["strain_limiting"]["solver"] == "sdpa", j' "$(reply 13)"; r=$?
check "... clicking the sdpa radio button switches the solver" status_is $r 0
printf 'step(1)\nstep(2)\nset("paused", true)\nstep(1)\nclick("Step")\nstats()\n' | "$taut" repl "$tmp/tear.lua" --out "$tmp/repl2" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a failing step keeps the session, end of input exits 0" status_is $rc 0
check "... naming the step and stage" grep -q "^error: step 1, stage strain: mesh 's': ipm infeasible" <(reply 2)
check "... paused, step() is refused" grep -q "^error: step: paused" <(reply 4)
check "... the state stays that before the failed step" grep -q '"step":1,' <(reply 6)
# no EGL vendor at all: stepping needs no GL context, a snapshot fails as one error line
printf 'step(2)\nstats()\nsnapshot("x")\nstep(1)\n' | __EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json "$taut" repl "$tmp/repl.lua" --out "$tmp/repl4" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "taut repl without EGL steps and exits 0" status_is $rc 0
check "... no GL context until the first snapshot" grep -q '"step":2,' <(reply 2)
check "... whose failure is one error line, then the session goes on" test "$(reply 3 | cut -c1-7)$(reply 4)" = "error: ok"
"$taut" repl "$tmp/missing.lua" --out "$tmp/repl3" </dev/null >"$tmp/out" 2>&1; rc=$?
check "taut repl of a missing scene exits 2" status_is $rc 2

# material presets: the list, and a scene whose mesh names one directly (no materials table)
"$taut" presets >"$tmp/presets.md"; rc=$?
check "taut presets exits 0" status_is $rc 0
check "... a Markdown row per measured fabric" test "$(grep -c '^| [a-z0-9-]* | ' "$tmp/presets.md")" = 11
check "... the same table as docs/scenes.md's" diff "$tmp/presets.md" <(grep -A11 '^| preset | specimen' "$src/docs/scenes.md")
/usr/bin/python3 -c 'import json, sys; p = json.load(sys.stdin); assert len(p) == 10 and all(x["bend"] > 0 and x["density"] > 0 for x in p), p' < <("$taut" presets --json); r=$?
check "... and as JSON" status_is $r 0
cat >"$tmp/preset.lua" <<'LUA'
return { dt = 0.01, steps = 2,
  meshes = { { name = "s", material = "11oz-black-denim", grid = { size = {0.2, 0.2}, resolution = {4, 4} } } },
  pins = { { name = "p", mesh = "s", vertices = {0, 4} } }, render = false }
LUA
"$taut" run "$tmp/preset.lua" --out "$tmp/preset" --quiet >/dev/null 2>&1; rc=$?
check "a scene whose mesh names a preset runs" status_is $rc 0
/usr/bin/python3 -c 'import json, sys; m = json.load(open(sys.argv[1]))["materials"]; assert len(m) == 1 and m[0]["preset"] == "11oz-black-denim" and m[0]["density"] == 0.324, m' "$tmp/preset/report.json"; r=$?
check "... and its report names the preset and the numbers it gave" status_is $r 0

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
