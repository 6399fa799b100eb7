#!/usr/bin/env python3
"""Writes two surfaces of revolution about the y axis, open at both ends, every triangle
counter-clockwise seen from outside (the side away from the axis):
  funnel.obj: a cone frustum, radius 0.55 m at y = 0.4 m narrowing to 0.2 m at y = 0, then a
              neck of radius 0.2 m down to y = -0.2 m (48 segments, 12 rings: the funnel scene's
              obstacle; its mouth is wider than the scene's cloth, whose corners are 0.495 m from
              the axis, so the cloth never hangs over the open rim);
  tube.obj:   a cylinder of radius 0.2 m from y = 0 to y = 0.6 m (64 segments, 24 rings: the
              mannequin scene's cloth).
Run from this directory: ./make_surfaces.py"""
import math


def revolve(profile, segments, path, header):
    # profile: (radius, y) from top to bottom
    verts, faces = [], []
    for r, y in profile:
        for i in range(segments):
            a = 2 * math.pi * i / segments
            verts.append((r * math.cos(a), y, -r * math.sin(a)))
    for k in range(len(profile) - 1):
        for i in range(segments):
            j = (i + 1) % segments
            a, b = k * segments + i, k * segments + j
            c, d = a + segments, b + segments
            faces.append((a, c, d))
            faces.append((a, d, b))
    with open(path, "w") as f:
        f.write(header)
        for v in verts:
            f.write("v %.6f %.6f %.6f\n" % v)
        for t in faces:
            f.write("f %d %d %d\n" % (t[0] + 1, t[1] + 1, t[2] + 1))


funnel = [(0.55 - (0.55 - 0.2) * k / 8, 0.4 - 0.4 * k / 8) for k in range(9)] + [(0.2, -0.2 * k / 3) for k in range(1, 4)]
revolve(funnel, 48, "funnel.obj", "# funnel: written by make_surfaces.py\n")
tube = [(0.2, 0.6 - 0.6 * k / 24) for k in range(25)]
revolve(tube, 64, "tube.obj", "# tube: written by make_surfaces.py\n")
