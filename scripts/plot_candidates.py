#!/usr/bin/python3
"""Draws DIR/candidates.png from a dem_predict output folder.

    scripts/plot_candidates.py DIR

Reads DIR/summary.json (the candidates in order, and `metrics`: the key,
name and unit of every metric dem_predict writes) and DIR/<id>/forces.csv.
Left: the horizontal resistive force -fx_width of every candidate against
time. Right: every metric of summary.json's list, one panel each, one bar
per candidate, so a metric added to the library appears here unchanged.
Written through a temporary renamed into place.
"""
import csv
import json
import math
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def value(c, key):
    v = c.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else float("nan")


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    cands = summary["candidates"]
    metrics = summary.get("metrics")
    if not isinstance(metrics, list) or not metrics:
        sys.exit("plot_candidates.py: %s/summary.json has no `metrics` list" % out)
    cols = 4
    rows = int(math.ceil(len(metrics) / cols))
    fig = plt.figure(figsize=(8 + 3.2 * cols, max(4.5, 3.4 * rows)))
    grid = fig.add_gridspec(rows, cols + 2)
    ax = fig.add_subplot(grid[:, :2])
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
    colours = ["C%d" % (k % 10) for k in range(len(ids))]
    for k, m in enumerate(metrics):
        ax = fig.add_subplot(grid[k // cols, 2 + k % cols])
        ax.barh(range(len(ids)), [value(c, m["key"]) for c in cands], color=colours)
        ax.set_yticks(range(len(ids)))
        ax.set_yticklabels(ids, fontsize=6)
        ax.invert_yaxis()
        unit = m.get("unit", "-")
        ax.set_xlabel("%s [%s]" % (m.get("name", m["key"]).replace("_", " "), unit))
    fig.suptitle("dem_predict: %d candidates, %.1f candidate-seconds per wall second on %d thread(s)" % (
        len(cands), summary["candidate_seconds_per_wall_second"] or 0, summary["threads"]))
    fig.tight_layout()
    tmp = os.path.join(out, ".candidates.png.partial")
    fig.savefig(tmp, dpi=110, format="png")
    os.replace(tmp, os.path.join(out, "candidates.png"))


if __name__ == "__main__":
    try:
        main()
    except (OSError, ValueError, KeyError, IndexError, TypeError) as e:  # a missing or damaged input, named
        print("plot_candidates.py %s: bad input: %s: %s" % (" ".join(sys.argv[1:]), type(e).__name__, e), file=sys.stderr)
        sys.exit(2)
