#!/usr/bin/env python3
"""Plots a `taut bench collision` directory: per scene, collision time per step (detection plus
response, log scale) and detect/project iterations per step against the step, sdp and iiz together.
Usage: plot_collision.py DIR   (reads DIR/bench.json and DIR/traces/*.csv, writes DIR/plots/SCENE.png)"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402


def save(fig, path):
    """Written under a temporary name and renamed: a plot is whole or absent."""
    tmp = path + ".part.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)


FLOOR = 1e-6  # s: log axis; a step without collision time is drawn here


def read_trace(path):
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def main(d):
    with open(os.path.join(d, "bench.json")) as f:
        bench = json.load(f)
    os.makedirs(os.path.join(d, "plots"), exist_ok=True)
    scenes = []
    for run in bench["runs"]:
        if run["scene"] not in scenes:
            scenes.append(run["scene"])
    for scene in scenes:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
        title = scene
        for run in (r for r in bench["runs"] if r["scene"] == scene):
            tr = read_trace(os.path.join(d, run["trace_csv"]))
            ips = run["iterations_per_step"]
            label = "%s (%s, %s it/step)" % (run["response"], "completed" if run["completed"] else
                                             "failed at step %s" % run["failed_step"],
                                             "-" if ips is None else "%.2f" % ips)
            steps = [r["step"] for r in tr]
            a1.plot(steps, [max(r["ccd_s"] + r["response_s"], FLOOR) for r in tr], marker=".", ms=3, label=label)
            a2.plot(steps, [r["iterations"] for r in tr], marker=".", ms=3, label=label)
            fs = [r for r in tr if r["failsafe"] > 0]
            if fs:
                a2.plot([r["step"] for r in fs], [r["iterations"] for r in fs], "x", color="k", ms=5)
            title = "%s: %d triangles" % (scene, run["triangles"])
        a1.set_yscale("log")
        a1.set_ylabel("collision time per step (s): detection + response")
        a2.set_ylabel("detect/project iterations (x: fail-safe)")
        a2.yaxis.set_major_locator(MaxNLocator(integer=True))
        for a in (a1, a2):
            a.set_xlabel("step")
            a.grid(True, which="both", alpha=0.3)
            a.legend(fontsize=7)
        comp = [c for c in bench["comparison"] if c["scene"] == scene]
        if comp and comp[0].get("speedup") is not None:
            c = comp[0]
            title += ": iiz/sdp iterations %s, time %.2fx" % (
                "-" if c["iterations_ratio"] is None else "%.2fx" % c["iterations_ratio"], c["speedup"])
        if comp and comp[0].get("iiz_sl", {}).get("speedup") is not None:
            c = comp[0]["iiz_sl"]
            title += "; iiz+sl/sdp time %.2fx%s" % (c["speedup"], "" if c["same_guarantees"] else
                                                   " (not both held every guarantee)")
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        save(fig, os.path.join(d, "plots", scene + ".png"))
        plt.close(fig)


if __name__ == "__main__":
    main(sys.argv[1])
