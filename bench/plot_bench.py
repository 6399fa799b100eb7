#!/usr/bin/env python3
"""Plots a `taut bench` directory: error against wall time for every case, all solvers of a case
on one figure (max violation and relative objective gap, log scale), and ipm's scaling.
Usage: plot_bench.py DIR   (reads DIR/bench.json and DIR/traces/*.csv, writes DIR/plots/*.png)"""
import csv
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


FLOOR = 1e-16  # log axes: zeros are drawn here


def read_trace(path):
    rows = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            rows.append({k: float(v) for k, v in r.items()})
    return rows


def pareto(d, bench, case):
    """Final error (the larger of violation and gap to the reference) against wall time, one point
    per setting; the front (bench.json's pareto_front) joined by a line."""
    # the bench's common floor: the coarsest reference accuracy among the case's results
    floor = max([r["rel_gap_floor"] for r in case["results"] if r.get("rel_gap_floor")] or [FLOOR])
    pts = []
    for r in case["results"]:
        if r.get("rel_gap") is None or r.get("max_violation") is None:
            continue
        pts.append((r["label"], max(r["wall_s"], 1e-4), max(r["max_violation"], r["rel_gap"], floor), r["flipped"]))
    if not pts:
        return
    fig, a = plt.subplots(figsize=(6.5, 4.6))
    for label, t, e, flipped in pts:
        a.plot([t], [e], "x" if flipped else "o", color="k" if flipped else None, label=label)
        a.annotate(label, (t, e), fontsize=6, xytext=(3, 3), textcoords="offset points")
    front = [p for p in pts if p[0] in case.get("pareto_front", [])]
    front.sort(key=lambda p: p[1])
    if front:
        a.plot([p[1] for p in front], [p[2] for p in front], "-", color="grey", lw=0.8)
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xlabel("wall time (s)")
    a.set_ylabel("final error: max(violation, gap to reference, floor) (1)")
    a.axhline(floor, color="grey", lw=0.8, ls=":")
    a.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=6)
    on = "yes" if case.get("default_on_front") else "NO"
    a.set_title("%s: Pareto front (x: flipped elements); default ipm on the front: %s\n%s"
                % (case["case"], on, bench.get("machine", "")), fontsize=8)
    fig.tight_layout()
    save(fig, os.path.join(d, "plots", case["case"] + "_pareto.png"))
    plt.close(fig)


def main(d):
    with open(os.path.join(d, "bench.json")) as f:
        bench = json.load(f)
    os.makedirs(os.path.join(d, "plots"), exist_ok=True)
    for case in bench["cases"]:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
        floors = set()
        for res in case["results"]:
            tr = read_trace(os.path.join(d, res["trace_csv"]))
            if not tr:
                continue
            t = [max(r["wall_s"], 1e-4) for r in tr]
            label = "%s (%s, %.2f s; vs %s)" % (res["label"], res["status"], res["wall_s"], res.get("reference"))
            if len(tr) == 1:
                label += ", one point"
            a1.plot(t, [max(r["max_violation"], FLOOR) for r in tr], marker=".", label=label)
            # the bench clamps gaps at the reference's certified accuracy; NaN: no reference
            gaps = [r["rel_gap"] for r in tr]
            if not all(math.isnan(g) for g in gaps):
                a2.plot(t, [max(g, FLOOR) for g in gaps], marker=".", label=label)
            if res.get("rel_gap_floor"):
                floors.add(res["rel_gap_floor"])
            flipped = [r for r in tr if r["flipped"] > 0]
            if flipped:
                a1.plot([max(r["wall_s"], 1e-4) for r in flipped], [max(r["max_violation"], FLOOR) for r in flipped],
                        "x", color="k", ms=4)
        lo, hi = case["limits"]
        cap = case.get("sdpa_capped")
        if cap and cap["points"]:
            pts = cap["points"]
            t = [max(q["wall_s"], 1e-4) for q in pts]
            label = "sdpa, one run per iteration cap 1..%d" % len(pts)
            a1.plot(t, [max(q["max_violation"] if q["max_violation"] is not None else 1.0, FLOOR) for q in pts],
                    "s--", ms=3, label=label)
            a2.plot(t, [max(q["rel_gap"] if q["rel_gap"] is not None else 1.0, FLOOR) for q in pts], "s--", ms=3,
                    label=label)
        for f in sorted(floors):
            a2.axhline(f, color="grey", lw=0.8, ls=":")
        for a, what in ((a1, "max strain violation (1)"), (a2, "relative objective gap to the reference (1)")):
            a.set_xscale("log")
            a.set_yscale("log")
            a.set_xlabel("wall time (s)")
            a.set_ylabel(what)
            a.grid(True, which="both", alpha=0.3)
        a1.axhline(1e-6, color="grey", lw=0.8, ls="--")
        a1.set_title("violation (x: iterates with flipped elements)", fontsize=9)
        refs = ", ".join("%s %.10g (gap %.0e)" % (r["solver"], r["objective"] or float("nan"), r["certified_gap"] or 1)
                         for r in case.get("references", []) if r["usable"])
        a2.set_title("refs: %s; dotted: floors" % (refs or "none usable"), fontsize=7)
        a1.legend(fontsize=7)
        fig.suptitle("%s: %d elements, limits [%g, %g]; %s" % (case["case"], case["elements"], lo, hi,
                                                                bench.get("machine", "")), fontsize=9)
        fig.tight_layout()
        save(fig, os.path.join(d, "plots", case["case"] + ".png"))
        plt.close(fig)
        pareto(d, bench, case)
    sc = bench.get("scaling")
    if sc:
        fig, a = plt.subplots(figsize=(5.5, 4.2))
        n, t = sc["elements"], sc["wall_s"]
        a.loglog(n, t, "o-", label="ipm")
        # the fitted power law through the geometric means
        gn = math.exp(sum(map(math.log, n)) / len(n))
        gt = math.exp(sum(map(math.log, t)) / len(t))
        k = sc["exponent"]
        a.loglog(n, [gt * (x / gn) ** k for x in n], "--", label="fit: n^%.2f" % k)
        a.loglog(n, [gt * (x / gn) ** 1.3 for x in n], ":", color="grey", label="n^1.3")
        a.set_xlabel("triangles")
        a.set_ylabel("wall time (s)")
        a.grid(True, which="both", alpha=0.3)
        a.legend()
        fig.tight_layout()
        save(fig, os.path.join(d, "plots", "scaling.png"))
        plt.close(fig)
    for case in bench.get("dynamic", []):
        # the strain stage's time and ipm's iterations per step, one line per mode
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
        for run in case["runs"]:
            rows = []
            with open(os.path.join(d, run["trace_csv"]), newline="") as f:
                rows = list(csv.DictReader(f))
            if not rows:
                continue
            steps = [int(r["step"]) for r in rows]
            label = "%s (median %.3f s%s)" % (run["mode"], run["strain_s_median"],
                                              ", stopped" if run["stopped"] else "")
            a1.plot(steps, [max(float(r["strain_s"]), 1e-5) for r in rows], marker=".", label=label)
            a2.plot(steps, [int(r["iterations"]) for r in rows], marker=".", label=run["mode"])
            if run["mode"] == "auto":
                g = [(int(r["step"]), float(r["strain_s"])) for r in rows if r["mode_used"] == "global"]
                if g:
                    a1.plot([s for s, _ in g], [max(t, 1e-5) for _, t in g], "s", mfc="none", color="k", ms=6,
                            label="auto chose global")
        a1.set_yscale("log")
        a1.set_ylabel("strain stage (s)")
        a2.set_ylabel("ipm iterations (all zones and rounds)")
        for a in (a1, a2):
            a.set_xlabel("step")
            a.grid(True, which="both", alpha=0.3)
            a.legend(fontsize=7)
        lo, hi = case["limits"]
        fig.suptitle("%s: %d triangles, limits [%g, %g], %g kg/m^2 (auto / better of the others: %.2f)" %
                     (case["case"], case["triangles"], lo, hi, case["density"], case["auto_over_best"]), fontsize=10)
        fig.tight_layout()
        save(fig, os.path.join(d, "plots", case["case"] + ".png"))
        plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
