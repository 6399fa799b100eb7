#!/usr/bin/env bash
# `taut bench all` and `taut bench collect` (issue 19, parts 4, 5 and 7): the quick run of every
# bench held to bench/guard.json (the CI guard: correctness figures only, never a time), the cells
# listed and run by GNU parallel and collected, a regression the guard must catch, bad input.
# usage: bench_all_test.sh TAUT_BINARY SOURCE_DIR
set -u
taut=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# shellcheck source=checks.sh
. "$(dirname "$0")/checks.sh"
cd "$src" || exit 1  # the collision cells name scenes under assets/scenes
guard="$src/bench/guard.json"

# The whole quick matrix, one cell after the other. Time rules are reported, not enforced: beside
# other tests a timing is noise.
"$taut" bench all --quick --no-plots --no-timing-rules --guard "$guard" --out "$tmp/all" >"$tmp/out" 2>"$tmp/err"; rc=$?
cat "$tmp/err"
check "bench all --quick holds the guard and exits 0" status_is $rc 0
check "... writes summary.md" test -s "$tmp/all/summary.md"
check "... whose guard section is clean" contains "$tmp/all/summary.md" "Every correctness figure is within its rule"
for t in strain strain_dynamic collision stability render; do
  check "... and csv/$t.csv" test -s "$tmp/all/csv/$t.csv"
done
check "... naming its machine" contains "$tmp/all/summary.md" "^- M1: "
"$taut" bench all --quick --no-plots --no-timing-rules --out "$tmp/all" --list >"$tmp/list" 2>/dev/null
ran=$(/usr/bin/python3 -c "import json,sys; print(len(json.load(open(sys.argv[1]))['cells']))" "$tmp/all/cells/cells.json")
check "--list prints one command per cell that bench all ran ($ran)" status_is "$(wc -l <"$tmp/list")" "$ran"

# Beyond one machine: the listed commands are independent; GNU parallel runs two of them, and
# collect merges what they wrote (docs/bench.md, "All benches").
if command -v parallel >/dev/null; then
  "$taut" bench all --quick --no-plots --no-timing-rules --out "$tmp/par" --list 2>/dev/null |
    grep -e "'strain_fig6'\|--case' 'fig6'" -e "'stretch_500'" >"$tmp/two"
  check "the list names the fig6 and stretch_500 cells" status_is "$(wc -l <"$tmp/two")" 2
  parallel -j2 <"$tmp/two" >"$tmp/par.out" 2>&1; rc=$?
  check "GNU parallel runs the two cells" status_is $rc 0
  "$taut" bench collect "$tmp/par/cells" --out "$tmp/par" --guard "$guard" >"$tmp/out" 2>"$tmp/err"; rc=$?
  check "collect merges them under the guard" status_is $rc 0
  check "... with the strain case" contains "$tmp/par/summary.md" "| fig6 | "
  check "... and the stability cell" contains "$tmp/par/summary.md" "| stretch_500 | yes"
else
  echo "note: skipped the GNU parallel check: no parallel (Debian package parallel; scripts/setup installs it)"
fi

# A regression the guard must catch: an ipm answer 0.01 past its limits, and a sdp run that left
# contacts, in copies of real results.
mkdir -p "$tmp/bad/a" "$tmp/bad/b"
/usr/bin/python3 - "$tmp/all/cells/strain_fig6/bench.json" "$tmp/bad/a/bench.json" \
  "$tmp/all/cells/collision_funnel/bench.json" "$tmp/bad/b/bench.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
for r in s["cases"][0]["results"]:
    if r["label"] == "ipm":
        r["max_violation"] = 0.01
json.dump(s, open(sys.argv[2], "w"))
c = json.load(open(sys.argv[3]))
for r in c["runs"]:
    if r["response"] == "sdp":
        r["remaining_max"] = 3
json.dump(c, open(sys.argv[4], "w"))
PY
"$taut" bench collect "$tmp/bad" --out "$tmp/bad_out" --guard "$guard" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a result past the guard exits 1" status_is $rc 1
check "... naming the strain rule and the case" contains "$tmp/err" "guard rule strain_violation broken at .*fig6 ipm: 0.01 > 1e-06"
check "... and the collision rule" contains "$tmp/err" "guard rule collision_remaining broken at .*funnel sdp: 3 > 0"
check "... also in summary.md" contains "$tmp/bad_out/summary.md" "strain_violation"
"$taut" bench collect "$tmp/bad" --out "$tmp/bad_out2" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "without a guard, collect only merges (exit 0)" status_is $rc 0

# A known exception (guard.json "known"): a full-size case may break its rule by up to the value
# recorded with its reason; worse than that, or in a quick result, it is broken.
mkdir -p "$tmp/known/full" "$tmp/known/worse" "$tmp/known/quick"
/usr/bin/python3 - "$guard" "$tmp/known/guard.json" "$tmp/all/cells/strain_fig6/bench.json" "$tmp/known" <<'PY'
import json, sys
g = json.load(open(sys.argv[1]))
g["known"] = [{"rule": "strain_reference_gap", "case": "fig6 ipm", "max": 1e-5, "why": "a test's reason"}]
json.dump(g, open(sys.argv[2], "w"))
for sub, gap, quick in (("full", 5e-6, False), ("worse", 2e-5, False), ("quick", 5e-6, True)):
    s = json.load(open(sys.argv[3]))
    s["quick"] = quick
    for r in s["cases"][0]["results"]:
        if r["label"] == "ipm":
            r["rel_gap"], r["rel_gap_floor"] = gap, 0
    json.dump(s, open(sys.argv[4] + "/" + sub + "/bench.json", "w"))
PY
"$taut" bench collect "$tmp/known/full" --out "$tmp/known/out1" --guard "$tmp/known/guard.json" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a known exception within its recorded value exits 0" status_is $rc 0
check "... listed in summary.md with its reason" contains "$tmp/known/out1/summary.md" "fig6 ipm: 5e-06 > 1e-06 (a known exception, recorded at most 1e-05). a test's reason"
check "... and on stderr" contains "$tmp/err" "guard rule strain_reference_gap broken at .*fig6 ipm: 5e-06 > 1e-06 (a known exception"
"$taut" bench collect "$tmp/known/worse" --out "$tmp/known/out2" --guard "$tmp/known/guard.json" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a known exception worse than recorded exits 1" status_is $rc 1
check "... saying so" contains "$tmp/err" "fig6 ipm: 2e-05 > 1e-06, and above the 1e-05 recorded as a known exception"
"$taut" bench collect "$tmp/known/quick" --out "$tmp/known/out3" --guard "$tmp/known/guard.json" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a quick result is held to the rule alone (exit 1)" status_is $rc 1
printf '{"rules": [{"id": "strain_violation", "max": 1e-6, "why": "w"}], "known": [{"rule": "strain_flipped", "case": "c", "max": 1, "why": "w"}]}' >"$tmp/badknown.json"
"$taut" bench collect "$tmp/all/cells" --out "$tmp/x" --guard "$tmp/badknown.json" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a known exception of a rule the file lacks exits 2" status_is $rc 2
check "... naming the key" contains "$tmp/err" "known\[0\].rule: expected the id of one of this file's rules"
printf '{"rules": [{"id": "cells_exit", "max": 0, "why": "w"}], "known": [{"rule": "cells_exit", "case": "c", "max": 1, "why": "w"}]}' >"$tmp/passfail.json"
"$taut" bench collect "$tmp/all/cells" --out "$tmp/x" --guard "$tmp/passfail.json" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a known exception of a pass/fail rule exits 2" status_is $rc 2

# bad input
printf '{"rules": [{"id": "strain_violation", "max": 1e-6}]}' >"$tmp/noreason.json"
"$taut" bench collect "$tmp/all/cells" --out "$tmp/x" --guard "$tmp/noreason.json" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a guard rule without its reason exits 2" status_is $rc 2
check "... naming the key" contains "$tmp/err" "rules\[0\].why: expected the reason"
printf '{"rules": [{"id": "faster", "max": 1, "why": "w"}]}' >"$tmp/unknown.json"
"$taut" bench all --quick --out "$tmp/x" --guard "$tmp/unknown.json" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "an unknown guard rule exits 2 before any cell runs" status_is $rc 2
check "... and ran nothing" test ! -e "$tmp/x/cells"
"$taut" bench all --quick --out "$tmp/all" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "bench all into a folder that holds results exits 2" status_is $rc 2
check "... saying so" contains "$tmp/err" "cells already holds results"
mkdir -p "$tmp/empty"
"$taut" bench collect "$tmp/empty" --out "$tmp/x" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "collect with no results exits 2" status_is $rc 2
"$taut" bench collect "$tmp/nowhere" --out "$tmp/x" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "collect of a missing folder exits 2, naming it" contains "$tmp/err" "nowhere: not a directory"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
