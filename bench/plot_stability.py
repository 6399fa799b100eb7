#!/usr/bin/env python3
"""Draws a `taut bench stability` directory as a grid: one tile per cell, green when it passed and
red when it failed, with its worst figures written in it.
Usage: plot_stability.py DIR   (reads DIR/stability.json, writes DIR/stability.png)"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, path):
    """Written under a temporary name and renamed: a plot is whole or absent."""
    tmp = path + ".part.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)


def figure_text(c):
    lines = [c["case"]]
    lines.append("%d/%d steps, %.1f s" % (c.get("steps_run", c["steps"]), c["steps"], c["wall_s"]))
    lines.append("violation %.3g, flipped %d" % (c["max_violation"], c["flipped"]))
    extra = "substeps <= %d" % c["substeps_max"]
    if c.get("energy_growth") is not None:
        extra += ", energy +%.2g" % c["energy_growth"]
    lines.append(extra)
    if not c["pass"]:
        lines.append(c["message"][:60])
    return "\n".join(lines)


def main(d):
    with open(os.path.join(d, "stability.json")) as f:
        bench = json.load(f)
    cells = bench["cells"]
    cols = 4
    rows = max(1, math.ceil(len(cells) / cols))
    fig, ax = plt.subplots(figsize=(4.2 * cols, 1.35 * rows + 0.6))
    ax.set_xlim(0, cols)
    ax.set_ylim(0, rows)
    ax.axis("off")
    for k, c in enumerate(cells):
        x, y = k % cols, rows - 1 - k // cols
        colour = "#b7e4b0" if c["pass"] else "#f4a9a0"
        ax.add_patch(plt.Rectangle((x + 0.02, y + 0.04), 0.96, 0.92, color=colour))
        ax.text(x + 0.06, y + 0.9, figure_text(c), va="top", ha="left", fontsize=7, family="monospace")
    passed = sum(1 for c in cells if c["pass"])
    title = "taut bench stability%s: %d of %d cells pass" % (" --quick" if bench.get("quick") else "", passed, len(cells))
    if "convergence" in bench:
        title += "; convergence: " + ("closer with each refinement" if bench["convergence"]["closer"] else "NOT closer")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    save(fig, os.path.join(d, "stability.png"))


if __name__ == "__main__":
    main(sys.argv[1])
