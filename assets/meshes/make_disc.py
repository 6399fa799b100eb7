#!/usr/bin/env python3
"""Writes disc.obj: a flat disc of radius 0.5 m in the xz-plane, 8 rings of 6k vertices
(217 vertices, 384 triangles, all normals +y). Run from this directory: ./make_disc.py"""
import math

RINGS, RADIUS = 8, 0.5
rings = [[(0.0, 0.0)]]
for k in range(1, RINGS + 1):
    r = RADIUS * k / RINGS
    rings.append([(r * math.cos(2 * math.pi * i / (6 * k)), r * math.sin(2 * math.pi * i / (6 * k))) for i in range(6 * k)])
index, verts = [], []
for ring in rings:
    index.append(list(range(len(verts), len(verts) + len(ring))))
    verts += ring

faces = []
for k in range(1, RINGS + 1):
    inner, outer = index[k - 1], index[k]
    ni, no = len(inner), len(outer)
    i = j = 0
    # zip the two rings by angle; each triangle is counter-clockwise seen from above the xy-plane
    while i < (ni if ni > 1 else 0) or j < no:
        adv_outer = ni == 1 or i == ni or (j < no and (j + 1) / no <= (i + 1) / ni)
        if adv_outer:
            faces.append((inner[i % ni], outer[j % no], outer[(j + 1) % no]))
            j += 1
        else:
            faces.append((inner[i % ni], outer[j % no], inner[(i + 1) % ni]))
            i += 1

with open("disc.obj", "w") as f:
    f.write(f"# disc of radius {RADIUS} m, {len(verts)} vertices, {len(faces)} triangles (make_disc.py)\n")
    for x, y in verts:
        f.write(f"v {x:.6f} 0 {-y:.6f}\n")  # (x, y) -> (x, 0, -y): counter-clockwise from +y
    for a, b, c in faces:
        f.write(f"f {a + 1} {b + 1} {c + 1}\n")
