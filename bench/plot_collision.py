#!/usr/bin/env python3
"""Plots a `taut bench collision` directory: per scene, collision time per step (detection plus
response, log scale) and detect/project iterations per step against the step, sdp and iiz together.
Also, per scene, error against time from every detection pass (DIR/plots/SCENE_passes.png): the
contacts each pass found (what the response so far left) and the strain violation of the
positions it examined, against the collision stage's wall time, within a typical step and a hard
one (sdp's median and slowest steps with contacts) and over the whole scene.
Usage: plot_collision.py DIR   (reads DIR/bench.json and DIR/traces/*.csv, writes DIR/plots/)"""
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
CONTACT_FLOOR = 0.5  # log axis: a pass that found no contact is drawn here
VIOLATION_FLOOR = 1e-9  # log axis: a violation at or below it (held: 1e-6) is drawn here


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
        passes_figure(d, bench, scene)


def passes_figure(d, bench, scene):
    """Contacts left and strain violation against the stage's wall time, pass by pass."""
    runs = [r for r in bench["runs"] if r["scene"] == scene and r.get("passes_csv")]
    if not runs:
        return
    traces = {r["response"]: read_trace(os.path.join(d, r["trace_csv"])) for r in runs}
    passes = {r["response"]: read_trace(os.path.join(d, r["passes_csv"])) for r in runs}
    # the steps shown: sdp's (else the first run's) median and slowest steps with contacts
    ref = traces.get("sdp") or traces[runs[0]["response"]]
    busy = sorted((r for r in ref if r["detected"] > 0), key=lambda r: r["ccd_s"] + r["response_s"])
    columns = []
    if busy:
        columns.append(("typical step %d (median collision time)" % busy[len(busy) // 2]["step"],
                        busy[len(busy) // 2]["step"]))
        columns.append(("hard step %d (slowest)" % busy[-1]["step"], busy[-1]["step"]))
    columns.append(("whole scene", None))
    fig, axes = plt.subplots(2, len(columns), figsize=(5 * len(columns), 7), squeeze=False)
    for col, (title, step) in enumerate(columns):
        for r in runs:
            name = r["response"]
            ps = passes[name]
            if step is not None:
                ps = [p for p in ps if p["step"] == step]
                t = [p["t_s"] for p in ps]
            else:  # the stage's time summed over the steps before, plus the pass's own
                start, t, last = {}, [], 0.0
                for row in traces[name]:
                    start[row["step"]] = last
                    last += row["ccd_s"] + row["response_s"]
                t = [start.get(p["step"], 0.0) + p["t_s"] for p in ps]
            if not ps:
                continue
            # within a step, lines from pass to pass; over the scene, the passes alone
            style = dict(marker=".", ms=4, lw=1, label=name) if step is not None else \
                dict(marker=".", ms=2, lw=0, label=name)
            axes[0][col].plot(t, [max(p["contacts"], CONTACT_FLOOR) for p in ps], **style)
            axes[1][col].plot(t, [max(p["violation"], VIOLATION_FLOOR) for p in ps], **style)
            checks = [(tt, p) for tt, p in zip(t, ps) if p["check"] > 0]
            if step is not None and checks:  # the independent final pass
                axes[0][col].plot([c[0] for c in checks], [max(c[1]["contacts"], CONTACT_FLOOR) for c in checks],
                                  "s", mfc="none", color="k", ms=6)
        axes[0][col].set_title(title, fontsize=9)
        axes[1][col].set_xlabel("collision stage wall time (s)" + (" within the step" if step is not None else
                                                                    ", summed over the steps"))
        for row in (0, 1):
            axes[row][col].set_yscale("log")
            if step is None:  # the responses' totals differ by orders of magnitude
                axes[row][col].set_xscale("log")
            axes[row][col].grid(True, which="both", alpha=0.3)
            axes[row][col].legend(fontsize=7)
    axes[0][0].set_ylabel("contacts found by the pass (0 drawn at %g;\nsquare: the final check)" % CONTACT_FLOOR)
    axes[1][0].set_ylabel("strain violation of its positions\n(at most %g drawn there; held: 1e-6)" % VIOLATION_FLOOR)
    fig.suptitle("%s: error against time, every detection pass" % scene, fontsize=10)
    fig.tight_layout()
    save(fig, os.path.join(d, "plots", scene + "_passes.png"))
    plt.close(fig)


if __name__ == "__main__":
    main(sys.argv[1])
