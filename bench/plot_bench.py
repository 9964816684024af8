#!/usr/bin/python3
"""Plots wall time against error from dem_bench's results.csv."""
import csv
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main(out_dir):
    rows = list(csv.DictReader(open(f"{out_dir}/results.csv")))
    fig, ax = plt.subplots(figsize=(8, 5.5))
    markers = {"reference": "*", "dt": "o", "skin": "s", "sleep": "^", "active zone": "v", "combined": "D",
               "float vs double": "P", "rebuild policy": "X"}
    for knob in dict.fromkeys(r["knob"] for r in rows):
        pts = [r for r in rows if r["knob"] == knob and r["stable"] == "1" and r["error_fx"] not in ("nan", "")]
        if not pts:
            continue
        us = [float(r["us_per_step"]) * 1e-5 / float(r["dt"]) for r in pts]  # us per 10 us simulated
        err = [max(float(r["error_fx"]), float(r["error_fy"])) for r in pts]
        ax.scatter(us, err, marker=markers.get(knob, "o"), s=60, label=knob)
        for r, x, y in zip(pts, us, err):
            ax.annotate(r["setting"], (x, y), fontsize=7, xytext=(4, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.text(0.01, 1.03, "seed-to-seed spread of the reference", color="grey", fontsize=8,
            transform=ax.get_yaxis_transform())
    ax.set_xlabel("wall time per 10 us of simulated time [us] (= 10 / real-time factor)")
    ax.set_ylabel("error / seed-to-seed std of the reference  (max of fx, fy)")
    ax.set_title("loader_dem: run time against error, paper scene")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(f"{out_dir}/run_time_vs_error.png", dpi=120)
    print(f"wrote {out_dir}/run_time_vs_error.png")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "bench/results")
