#!/usr/bin/env bash
# Faults and bad input (issue 21): flag errors, failures during a run, checkpoints and resume,
# signals, outputs that are whole or absent, progress without a terminal.
# usage: faults_test.sh TAUT_BINARY SOURCE_DIR
set -u
taut=$1
src=$2
tmp=$(mktemp -d)
trap '[ -n "${KEEP:-}" ] || rm -rf "$tmp"' EXIT
# shellcheck source=checks.sh
. "$(dirname "$0")/checks.sh"
py=/usr/bin/python3
one_line() { [ "$(wc -l <"$1")" -eq 1 ]; }
scene="$src/assets/scenes/hanging_cloth.lua"

# --- flags: one line, exit 2, the closest valid name ---------------------------------------------
flag_case() {  # flag_case EXPECTED_MESSAGE ARGS...
  local want=$1
  shift
  "$taut" "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  check "taut $* exits 2" status_is $rc 2
  check "... with one line: $want" one_line "$tmp/err"
  check "... saying it" contains "$tmp/err" "$want"
}
flag_case "taut run: unknown option --stpes; did you mean --steps?" run --stpes 5 "$scene" --out "$tmp/x"
flag_case "taut: unknown command 'frobnicate' (commands: run, snapshot, repl, bench, ccd-queries, presets)" frobnicate
flag_case "taut: unknown command 'rnu'; did you mean run?" rnu "$scene"
flag_case "taut bench: unknown benchmark 'strian'; did you mean strain?" bench strian --out "$tmp/x"
flag_case "taut bench: a benchmark is required: strain, collision, stability, render" bench
flag_case "taut run: --steps must be an integer >= 0, got -1" run "$scene" --out "$tmp/x" --steps -1
flag_case "taut run: --steps must be an integer >= 0, got 'abc'" run "$scene" --out "$tmp/x" --steps abc
flag_case "taut run: --steps must be an integer >= 0, got '2.5'" run "$scene" --out "$tmp/x" --steps 2.5
flag_case "taut run: --every must be an integer >= 1, got 0" run "$scene" --out "$tmp/x" --every 0
flag_case "taut run: --threads must be an integer >= 1, got 0" run "$scene" --out "$tmp/x" --threads 0
flag_case "taut run: --steps needs a value: INT >= 0" run "$scene" --out "$tmp/x" --steps
flag_case "taut run: --export must be one of obj, ply, vtk, pc2, got 'obk'; did you mean obj?" run "$scene" --out "$tmp/x" --export obk
flag_case "taut run: --out is required" run "$scene"
flag_case "taut run: unexpected argument 'extra'" run "$scene" extra --out "$tmp/x"
flag_case "taut snapshot: --tolerance must be a number >= 0 and <= 1, got 2" snapshot "$scene" --ref "$tmp/r" --tolerance 2
flag_case "taut run: --lua-seconds must be a number > 0, got 'nan'" run "$scene" --out "$tmp/x" --lua-seconds nan
flag_case "taut bench strain: --repeat must be an integer in 1..100, got 101" bench strain --out "$tmp/x" --repeat 101
: >"$tmp/file"
flag_case "taut: --out $tmp/file/x: cannot create directory" run "$scene" --out "$tmp/file/x" --steps 0 --no-frames
flag_case "taut: --out /dev/full: cannot create directory" run "$scene" --out /dev/full --steps 0 --no-frames

# every flag of every command's --help is in the README's usage
for cmd in "run" "snapshot" "repl" "bench strain" "bench collision" "bench stability" "bench render" "ccd-queries" "presets"; do
  # shellcheck disable=SC2086
  "$taut" $cmd --help | grep -o -- '--[a-z][a-z0-9-]*' | sort -u | grep -v -- '--help' >"$tmp/flags"
  while read -r f; do
    check "README documents taut $cmd $f" grep -q -- "taut $cmd .*$f\b" "$src/README.md"
  done <"$tmp/flags"
done

# --- failures during a run: exit 1, the failing step in the report, its state shown ---------------
cat >"$tmp/fail.lua" <<'LUA'
return { dt = 0.01, materials = { c = { kind = "cloth" } },
  meshes = { { name = "s", material = "c", grid = { resolution = {4, 4} } } },
  pins = { { name = "p", mesh = "s", vertices = {0, 4} } },
  render = { every = 2, width = 64, height = 48 },
  on_step = function(t, step)
    if step == 3 then error("the script gave up") end
  end }
LUA
"$taut" run "$tmp/fail.lua" --out "$tmp/fail" --steps 10 --export obj -q >"$tmp/out" 2>"$tmp/err"; rc=$?
check "an on_step error at step 3 exits 1" status_is $rc 1
check "... naming step, stage and the script's line" contains "$tmp/err" "taut: step 3, stage on_step: $tmp/fail.lua:6: the script gave up"
check "... and where the report is" contains "$tmp/err" "taut: report (status failed): $tmp/fail/report.json"
$py - "$tmp/fail/report.json" <<'PY'; r=$?
import json, sys
j = json.load(open(sys.argv[1]))
s, f = j["summary"], j["steps"][-1]
assert s["status"] == "failed" and s["steps"] == 3 and "step 3, stage on_step" in s["error"], s
assert len(j["steps"]) == 4 and f["failed"] and f["stage"] == "on_step" and f["step"] == 3, f
assert not f["verdict"]["held"] and f["verdict"]["failed"] == "on_step", f
assert s["frame_steps"] == [0, 2, 3], s["frame_steps"]  # the last completed state is shown
PY
check "... the report has the 3 steps and the failing one, and the last state is rendered" status_is $r 0
check "... and exported" test -s "$tmp/fail/meshes/0002.obj"

printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {2, 2} } } },\n  pins = { { name = "p", mesh = "s", vertices = {0} } },\n  render = false,\n  on_step = function(t, step)\n    return { q = { translate = {0, 0, 0} } }\n  end }\n' >"$tmp/name.lua"
"$taut" run "$tmp/name.lua" --out "$tmp/name" --steps 2 -q >"$tmp/out" 2>"$tmp/err"; rc=$?
check "an unknown name returned by on_step exits 1" status_is $rc 1
check "... naming the line of on_step" contains "$tmp/err" "$tmp/name.lua:5: on_step at step 0: q: not a pin or obstacle of this scene"

# a step that fails (a pin thrown to 1e300 m): its state is in the report, not rendered (not finite)
printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {2, 2} } } },\n  pins = { { name = "p", mesh = "s", vertices = {0} } },\n  on_step = function(t, step) if step == 2 then return { p = { translate = {1e300, 0, 0} } } end end,\n  render = { every = 1, width = 64, height = 48 } }\n' >"$tmp/blow.lua"
"$taut" run "$tmp/blow.lua" --out "$tmp/blow" --steps 5 -q >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a failing step exits 1" status_is $rc 1
$py -c 'import json, sys; j = json.load(open(sys.argv[1])); f = j["steps"][-1]; assert f["failed"] and f["step"] == 2 and f["stage"] != "on_step", f; assert "NaN" not in open(sys.argv[1]).read()' "$tmp/blow/report.json"; r=$?
check "... the failing step is in the report, without NaN" status_is $r 0

# --every 4 over 10 steps: the last state is rendered too
"$taut" run "$tmp/name.lua" --out "$tmp/ev" --steps 0 -q >/dev/null 2>&1
sed -e 's/render = false,/render = { every = 4, width = 64, height = 48 },/' -e 's/return { q = .*/return nil/' "$tmp/name.lua" >"$tmp/ev.lua"
"$taut" run "$tmp/ev.lua" --out "$tmp/ev" --steps 10 -q >"$tmp/out" 2>&1; rc=$?
check "10 steps at every = 4 run" status_is $rc 0
check "... frames of steps 0, 4, 8 and 10" test -s "$tmp/ev/frames/0003.png" -a ! -e "$tmp/ev/frames/0004.png"
$py -c 'import json, sys; assert json.load(open(sys.argv[1]))["summary"]["frame_steps"] == [0, 4, 8, 10]' "$tmp/ev/report.json"; r=$?
check "... listed in frame_steps" status_is $r 0

# --- outputs: whole or absent --------------------------------------------------------------------
# a file-size limit (as a full disk would) fails the first frame: one line, exit 1, no partial file
sed 's/width = 64, height = 48/width = 640, height = 480/' "$tmp/ev.lua" >"$tmp/big.lua"
(ulimit -f 16; "$taut" run "$tmp/big.lua" --out "$tmp/full" --steps 4 -q >"$tmp/out" 2>"$tmp/err"); rc=$?
check "a write that fails (file size limit) exits 1" status_is $rc 1
check "... naming the step, stage and file" contains "$tmp/err" "taut: step 0, stage render: $tmp/full/frames/0000.png: cannot write: File too large"
check "... leaving no partial frame" test ! -e "$tmp/full/frames/0000.png" -a ! -e "$tmp/full/frames/0000.png.part"
check "... and a report that says so" contains "$tmp/full/report.json" '"status": "failed"'

# --- checkpoints, signals and resume -------------------------------------------------------------
cat >"$tmp/slow.lua" <<'LUA'
return {
  name = "slow", dt = 0.01, steps = 30,
  materials = { c = { kind = "cloth", stretch = 50, strain_limits = { 0.999, 1.001 } } },
  meshes = { { name = "s", material = "c", grid = { size = {1, 1}, resolution = {24, 24}, plane = "xz", center = {0, 1, 0} } } },
  pins = { { name = "p", mesh = "s", vertices = {600, 624} } },
  obstacles = { { name = "ball", sphere = { radius = 0.15 }, position = {0.1, 0.6, 0.3}, velocity = {0, 0, -1.5} } },
  collisions = { response = "sdp", thickness = 2e-3 },
  render = { every = 3, width = 96, height = 72, overlay = false },
}
LUA
"$taut" run "$tmp/slow.lua" --out "$tmp/whole" --export ply -q >"$tmp/out" 2>&1; rc=$?
check "the uninterrupted run" status_is $rc 0
# stopped by SIGTERM once a checkpoint is written
"$taut" run "$tmp/slow.lua" --out "$tmp/cut" --export ply --checkpoint-every 4 >"$tmp/out" 2>"$tmp/err" &
pid=$!
for _ in $(seq 6000); do [ -e "$tmp/cut/checkpoints/step_00000008.ckpt" ] && break; sleep 0.05; done  # up to 300 s (sanitizer builds)
sleep 0.3
start=$(date +%s.%N)
kill -TERM $pid
wait $pid; rc=$?
took=$(echo "$(date +%s.%N) - $start" | bc)
check "SIGTERM mid-run exits 143" status_is $rc 143
check "... within 2 s (took $took s)" test "$(echo "$took < 2" | bc)" -eq 1
check "... saying where the report and checkpoint are" contains "$tmp/err" "stopped by SIGTERM during step [0-9]*: the step in progress was abandoned; report $tmp/cut/report.json, checkpoint $tmp/cut/checkpoints/step_"
$py - "$tmp/cut/report.json" <<'PY'; r=$?
import json, sys
j = json.load(open(sys.argv[1]))
s = j["summary"]
assert s["status"] == "interrupted" and s["steps"] == len(j["steps"]) >= 8, s
assert s["frame_steps"][-1] == s["steps"], s["frame_steps"]  # the last completed state is rendered
assert s["checkpoint"] == "checkpoints/step_%08d.ckpt" % s["steps"], s
PY
check "... the report (interrupted), the last frame and a checkpoint of the last completed step" status_is $r 0
check "... at most two checkpoints kept" test "$(ls "$tmp/cut/checkpoints" | wc -l)" -le 2
"$taut" run "$tmp/slow.lua" --out "$tmp/cut" --export ply --checkpoint-every 4 -q --resume >"$tmp/out" 2>"$tmp/err"; rc=$?
check "--resume finishes the run" status_is $rc 0
$py - "$tmp/whole/report.json" "$tmp/cut/report.json" <<'PY'; r=$?
import json, sys
def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items()
                if k not in ("resumed", "checkpoint", "provenance") and (k == "simulated_s" or not (k in ("wall_s", "frame_s") or k.endswith("_s")))}
    if isinstance(o, list):
        return [strip(v) for v in o]
    return o
a, b = (json.load(open(f)) for f in sys.argv[1:])
assert b["resumed"][0]["from_step"] >= 8, b.get("resumed")
assert strip(a) == strip(b), [k for k in a["steps"][0] if strip(a["steps"][0]).get(k) != strip(b["steps"][0]).get(k)]
PY
check "... with the uninterrupted run's report figures, bit for bit" status_is $r 0
same_files() { [ "$(cd "$1" && ls)" = "$(cd "$2" && ls)" ] && for f in "$1"/*; do cmp -s "$f" "$2/$(basename "$f")" || return 1; done; }
check "... its frames" same_files "$tmp/whole/frames" "$tmp/cut/frames"
check "... and its exported meshes" same_files "$tmp/whole/meshes" "$tmp/cut/meshes"
"$taut" run "$tmp/slow.lua" --out "$tmp/cut" --steps 33 --export ply -q --resume >"$tmp/out" 2>"$tmp/err"; rc=$?
check "--resume with more --steps goes on from the newest checkpoint" status_is $rc 0
check "... to step 33" contains "$tmp/cut/report.json" '"steps": 33'

"$taut" run "$tmp/slow.lua" --out "$tmp/none" --resume -q >"$tmp/out" 2>"$tmp/err"; rc=$?
check "--resume without a checkpoint exits 2" status_is $rc 2
check "... saying so" contains "$tmp/err" "taut: --resume: no checkpoint in $tmp/none/checkpoints"
"$taut" run "$tmp/slow.lua" --out "$tmp/cut" --every 2 --export ply -q --resume >"$tmp/out" 2>"$tmp/err"; rc=$?
check "--resume with another --every exits 2" status_is $rc 2
check "... naming it" contains "$tmp/err" "was written with every = 3, this run has 2"
sed 's/steps = 30/steps = 31/' "$tmp/slow.lua" >"$tmp/slow2.lua"
mkdir -p "$tmp/other" && cp -r "$tmp/cut/checkpoints" "$tmp/other/"
"$taut" run "$tmp/slow2.lua" --out "$tmp/other" --export ply -q --resume >"$tmp/out" 2>"$tmp/err"; rc=$?
check "--resume of another scene's checkpoint exits 2" status_is $rc 2
check "... saying the scene changed" contains "$tmp/err" "was written for another text of $tmp/slow2.lua"
newest=$(ls "$tmp/cut/checkpoints"/*.ckpt | tail -1)
head -c 100 "$newest" >"$newest.cut" && mv "$newest.cut" "$newest"
"$taut" run "$tmp/slow.lua" --out "$tmp/cut" --export ply -q --resume >"$tmp/out" 2>"$tmp/err"; rc=$?
check "--resume from a truncated checkpoint exits 2" status_is $rc 2
check "... naming the file" contains "$tmp/err" "taut: --resume: $newest: not a taut checkpoint"

# SIGINT during a long on_step: the script gives way too
printf 'return { dt = 0.01, materials = { c = { kind = "cloth" } },\n  meshes = { { name = "s", material = "c", grid = { resolution = {2, 2} } } },\n  render = false,\n  on_step = function(t, step) if step == 2 then local x = 0; while true do x = x + 1 end end end }\n' >"$tmp/spin.lua"
"$taut" run "$tmp/spin.lua" --out "$tmp/spin" --steps 5 --lua-seconds 60 --lua-instructions 100000000000 -q >"$tmp/out" 2>"$tmp/err" &
pid=$!
sleep 1.5  # steps 0 and 1 take milliseconds; then on_step spins
kill -INT $pid
start=$(date +%s.%N)
wait $pid; rc=$?
took=$(echo "$(date +%s.%N) - $start" | bc)
check "SIGINT during a runaway on_step exits 130" status_is $rc 130
check "... within 2 s (took $took s)" test "$(echo "$took < 2" | bc)" -eq 1
check "... keeping the 2 completed steps" contains "$tmp/spin/report.json" '"status": "interrupted"'

# a vanished output folder: one line, exit 1
"$taut" run "$tmp/slow.lua" --out "$tmp/gone" -q >"$tmp/out" 2>"$tmp/err" &
pid=$!
for _ in $(seq 6000); do [ -e "$tmp/gone/frames/0001.png" ] && break; sleep 0.05; done
rm -rf "$tmp/gone"
wait $pid; rc=$?
check "an output folder removed during the run exits 1" status_is $rc 1
check "... with a line naming the step, the stage and the file" grep -q "^taut: step [0-9]*, stage [a-z]*: $tmp/gone/.*: cannot write: No such file or directory" "$tmp/err"

# --- progress without a terminal ------------------------------------------------------------------
"$taut" run "$tmp/slow.lua" --out "$tmp/prog" --steps 6 --no-frames >"$tmp/out" 2>"$tmp/err"; rc=$?
check "without a terminal, progress lines go to stderr" grep -q "^slow: step 6/6, t = 0.06 s, .* ms/step, 0 s left$" "$tmp/err"
"$taut" run "$tmp/slow.lua" --out "$tmp/prog" --steps 2 --no-frames -q >"$tmp/out" 2>"$tmp/err"; rc=$?
check "... and --quiet silences them" test ! -s "$tmp/err"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
