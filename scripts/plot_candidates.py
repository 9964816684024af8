#!/usr/bin/python3
"""Draws DIR/candidates.png from a dem_predict output folder.

    scripts/plot_candidates.py DIR

Reads DIR/summary.json (the candidates, in order) and DIR/<id>/forces.csv.
Left: the horizontal resistive force -fx_width of every candidate against
time. Right: the
candidates' metrics side by side (payload, work, peak resistive force), one
bar per candidate. Written through a temporary renamed into place.
"""
import csv
import json
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    cands = summary["candidates"]
    fig, axes = plt.subplots(1, 4, figsize=(18, 4.5), gridspec_kw={"width_ratios": [2.2, 1, 1, 1]})
    ax = axes[0]
    for c in cands:
        path = os.path.join(out, c["id"], "forces.csv")
        if not os.path.exists(path):
            continue
        t, fx = [], []
        with open(path) as f:
            for row in csv.DictReader(f):
                t.append(float(row["t"]))
                fx.append(-float(row["fx_width"]))
        ax.plot(t, fx, lw=0.8, label=c["id"])
    ax.set_xlabel("time from the fork [s]")
    ax.set_ylabel("horizontal resistive force -fx, width-scaled [N]")
    ax.set_title("forces per candidate")
    if len(cands) <= 16:
        ax.legend(fontsize=6, ncol=2)
    ids = [c["id"] for c in cands]
    for ax, key, label in ((axes[1], "payload_kg", "payload [kg]"), (axes[2], "work_J", "work [J]"),
                           (axes[3], "peak_resistive_force_N", "peak resistive force [N]")):
        vals = [c[key] if c[key] is not None else float("nan") for c in cands]
        ax.barh(range(len(ids)), vals, color=["C%d" % (k % 10) for k in range(len(ids))])
        ax.set_yticks(range(len(ids)))
        ax.set_yticklabels(ids, fontsize=6)
        ax.invert_yaxis()
        ax.set_xlabel(label)
    fig.suptitle("dem_predict: %d candidates, %.1f candidate-seconds per wall second on %d thread(s)" % (
        len(cands), summary["candidate_seconds_per_wall_second"] or 0, summary["threads"]))
    fig.tight_layout()
    tmp = os.path.join(out, ".candidates.png.partial")
    fig.savefig(tmp, dpi=110, format="png")
    os.replace(tmp, os.path.join(out, "candidates.png"))


if __name__ == "__main__":
    main()
