#!/usr/bin/env bash
# Exports for the field's viewers (issue 22): OBJ at full precision, a ParaView series read back by
# an independent reader (meshio), a PC2 point cache read back by a reader written here from the
# format's definition, and each resumed as an uninterrupted run would have written it.
# usage: export_test.sh TAUT_BINARY SOURCE_DIR
set -u
taut=$1
src=$2
tmp=$(mktemp -d)
trap '[ -n "${KEEP:-}" ] || rm -rf "$tmp"' EXIT
# shellcheck source=checks.sh
. "$(dirname "$0")/checks.sh"
cloth="$src/assets/scenes/hanging_cloth.lua"
solid="$src/assets/scenes/drape_bar.lua"

# a Python that has meshio (Debian's python3-meshio, installed by scripts/setup), else the VTK
# checks say they are skipped
meshio_py=""
for p in python3 /usr/bin/python3; do
  if "$p" -c "import meshio" 2>/dev/null; then meshio_py=$p; break; fi
done

# --- OBJ: full precision (the same doubles as the VTK points) ------------------------------------
"$taut" run "$cloth" --out "$tmp/obj" --steps 6 --every 3 --no-frames -q --export obj; rc=$?
check "--export obj runs" status_is $rc 0
"$taut" run "$cloth" --out "$tmp/vtk" --steps 6 --every 3 --no-frames -q --export vtk; rc=$?
check "--export vtk runs" status_is $rc 0
check "... writing NNNN.vtu for frames 0..2 and series.pvd" \
  test -s "$tmp/vtk/meshes/0000.vtu" -a -s "$tmp/vtk/meshes/0002.vtu" -a ! -e "$tmp/vtk/meshes/0003.vtu" \
  -a -s "$tmp/vtk/meshes/series.pvd"
python3 - "$tmp/obj/meshes/0002.obj" "$tmp/vtk/meshes/0002.vtu" <<'PY' && r=0 || r=1
import re, sys
obj = [tuple(float(t) for t in l.split()[1:4]) for l in open(sys.argv[1]) if l.startswith("v ")]
text = open(sys.argv[2]).read()
pts = re.search(r"<Points>\s*<DataArray[^>]*>(.*?)</DataArray>", text, re.S).group(1).split()
vtk = [tuple(float(t) for t in pts[i:i + 3]) for i in range(0, len(pts), 3)]
# hanging_cloth's vertices are all on its surface and keep the scene's order in both
assert len(obj) == len(vtk) == 1089, (len(obj), len(vtk))
assert obj == vtk, "OBJ and VTK positions differ"
# 17 significant digits: some coordinate needs more than float's 9 to read back as itself
assert any(abs(float("%.9g" % c) - c) > 0 for p in obj for c in p), "positions look rounded to float"
PY
check "... OBJ positions read back as the same doubles as the VTK points (full precision)" status_is $r 0

# --- VTK: read back by meshio; solids as tetrahedra ------------------------------------------------
if [ -n "$meshio_py" ]; then
  "$taut" run "$solid" --out "$tmp/bar" --steps 6 --every 3 --no-frames -q --export vtk; rc=$?
  check "--export vtk runs on a solid" status_is $rc 0
  "$meshio_py" - "$tmp/vtk" "$tmp/bar" "$tmp/vtk/report.json" <<'PY' && r=0 || r=1
import json, os, re, sys
import meshio, numpy as np
cloth, bar, report = sys.argv[1], sys.argv[2], json.load(open(sys.argv[3]))
# the series: one data set per frame, at the frame's time
pvd = open(os.path.join(cloth, "meshes", "series.pvd")).read()
steps = re.findall(r'<DataSet timestep="([^"]+)"[^>]*file="([^"]+)"', pvd)
assert [(float(t), f) for t, f in steps] == [(0.0, "0000.vtu"), (0.03, "0001.vtu"), (0.06, "0002.vtu")], steps
m = meshio.read(os.path.join(cloth, "meshes", "0002.vtu"))
assert [c.type for c in m.cells] == ["triangle"] and len(m.cells[0].data) == 2048, m
smax = m.cell_data["sigma_max"][0].ravel()
smin = m.cell_data["sigma_min"][0].ravel()
s = report["steps"][5]["strain"]
# the cells carry the strain the report measured at that step
assert abs(smax.max() - s["max_sigma"]) < 1e-12 and abs(smin.min() - s["min_sigma"]) < 1e-12, (smax.max(), s)
assert m.cell_data["violation"][0].max() <= 1e-6 and m.cell_data["flipped"][0].sum() == 0
v = m.point_data["velocity"]
assert v.shape == (1089, 3) and np.isfinite(v).all() and np.abs(v).max() > 0
assert m.point_data["pinned"].sum() == 2      # hanging_cloth hangs by two corners
# the velocity is the step's: (x_k - x_{k-1}) / dt between the last two steps is not available
# here, but frame 0 is at rest
assert np.abs(meshio.read(os.path.join(cloth, "meshes", "0000.vtu")).point_data["velocity"]).max() == 0
b = meshio.read(os.path.join(bar, "meshes", "0001.vtu"))
assert [c.type for c in b.cells] == ["tetra"], [c.type for c in b.cells]
assert len(b.points) > 0 and len(b.cells[0].data) == 1920, (len(b.points), len(b.cells[0].data))
PY
  check "... meshio reads the series: frames at their times, cells with strain, points with velocity, solids as tetrahedra" status_is $r 0
else
  echo "skip VTK read-back: no Python with meshio (apt-get install python3-meshio; scripts/setup does)"
fi

# --- PC2: a reader from the format's definition -----------------------------------------------
"$taut" run "$cloth" --out "$tmp/pc2" --steps 6 --every 3 --no-frames -q --export pc2; rc=$?
check "--export pc2 runs" status_is $rc 0
check "... writing the rest mesh sheet.obj and its cache sheet.pc2" test -s "$tmp/pc2/meshes/sheet.obj" -a -s "$tmp/pc2/meshes/sheet.pc2"
cat >"$tmp/pc2.py" <<'PY'
import struct, sys
def read_pc2(path):
    data = open(path, "rb").read()
    # char[12] "POINTCACHE2\0", int32 version, int32 points, float32 start, float32 rate, int32 samples
    sig, version, points, start, rate, samples = struct.unpack("<12siiffi", data[:32])
    assert sig == b"POINTCACHE2\0" and version == 1, (sig, version)
    assert len(data) == 32 + samples * points * 12, (len(data), samples, points)
    frames = []
    for s in range(samples):
        off = 32 + s * points * 12
        xyz = struct.unpack("<%df" % (3 * points), data[off:off + 12 * points])
        frames.append([xyz[3 * i:3 * i + 3] for i in range(points)])
    return start, rate, frames
PY
python3 - "$tmp/pc2.py" "$tmp/pc2/meshes" "$tmp/obj/meshes" <<'PY' && r=0 || r=1
import os, struct, sys
sys.path.insert(0, os.path.dirname(sys.argv[1])); from pc2 import read_pc2
d, objs = sys.argv[2], sys.argv[3]
start, rate, frames = read_pc2(os.path.join(d, "sheet.pc2"))
assert start == 0.0 and rate == 1.0 and len(frames) == 3 and len(frames[0]) == 1089, (start, rate, len(frames))
rest = [tuple(float(t) for t in l.split()[1:4]) for l in open(os.path.join(d, "sheet.obj")) if l.startswith("v ")]
f32 = lambda x: struct.unpack("<f", struct.pack("<f", x))[0]
assert frames[0] == [tuple(f32(c) for c in p) for p in rest], "frame 0 is not the rest mesh"
for k in (1, 2):
    obj = [tuple(float(t) for t in l.split()[1:4]) for l in open(os.path.join(objs, "%04d.obj" % k)) if l.startswith("v ")]
    assert frames[k] == [tuple(f32(c) for c in p) for p in obj], "PC2 frame %d differs from the OBJ export" % k
PY
check "... the cache reads back: header, rest frame, every frame as the OBJ export (single precision)" status_is $r 0

# --- resume: the same files as an uninterrupted run -----------------------------------------------
# the first run goes on past its last checkpoint (step 4) to step 6, so the resumed run must first
# cut the cache and the series back to the checkpoint's frames
for fmt in pc2 vtk; do
  "$taut" run "$cloth" --out "$tmp/r_$fmt" --steps 6 --every 2 --no-frames -q --export $fmt --checkpoint-every 4 >/dev/null 2>&1
  "$taut" run "$cloth" --out "$tmp/r_$fmt" --steps 8 --every 2 --no-frames -q --export $fmt --checkpoint-every 4 --resume >/dev/null 2>&1; rc=$?
  check "--export $fmt: a run resumed from step 4 (frames to step 6 already written) finishes" status_is $rc 0
  "$taut" run "$cloth" --out "$tmp/u_$fmt" --steps 8 --every 2 --no-frames -q --export $fmt >/dev/null 2>&1
done
check "... its PC2 cache is the uninterrupted run's, byte for byte" cmp -s "$tmp/r_pc2/meshes/sheet.pc2" "$tmp/u_pc2/meshes/sheet.pc2"
check "... its VTK series is the uninterrupted run's" \
  sh -c "cmp -s '$tmp/r_vtk/meshes/series.pvd' '$tmp/u_vtk/meshes/series.pvd' && cmp -s '$tmp/r_vtk/meshes/0004.vtu' '$tmp/u_vtk/meshes/0004.vtu'"

"$taut" run "$cloth" --out "$tmp/bad" --export stl >"$tmp/err" 2>&1; rc=$?
check "--export with an unknown format is bad input" status_is $rc 2
check "... naming the formats" contains "$tmp/err" "obj, ply, vtk, pc2"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
