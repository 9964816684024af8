#!/usr/bin/python3
"""Plots run time against error from dem_bench's results.csv: CPU time of
the stepping loop per 10 us simulated (wall time for a results.csv written
before dem_bench recorded CPU time), the settings on the front joined."""
import csv
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main(out_dir):
    rows = list(csv.DictReader(open(f"{out_dir}/results.csv")))
    cpu = all(r.get("cpu_us_per_step") not in (None, "") for r in rows)
    col = "cpu_us_per_step" if cpu else "us_per_step"
    fig, ax = plt.subplots(figsize=(9, 6))
    markers = {"reference": "*", "dt": "o", "skin": "s", "sleep": "^", "active zone": "v", "combined": "D",
               "float vs double": "P", "rebuild policy": "X", "fast profile": "h"}
    good = [r for r in rows if r["stable"] == "1" and r["error_fx"] not in ("nan", "")]

    def cost(r):
        return float(r[col]) * 1e-5 / float(r["dt"])  # us per 10 us simulated

    def err(r):
        return max(float(r["error_fx"]), float(r["error_fy"]))

    for knob in dict.fromkeys(r["knob"] for r in rows):
        pts = [r for r in good if r["knob"] == knob]
        if not pts:
            continue
        ax.scatter([cost(r) for r in pts], [err(r) for r in pts], marker=markers.get(knob, "o"),
                   s=90 if knob == "fast profile" else 60, label=knob)
        for r in pts:
            ax.annotate(r["setting"], (cost(r), err(r)), fontsize=7, xytext=(4, 3), textcoords="offset points")
    front = [r for r in good if not any(cost(o) < cost(r) and err(o) < err(r) for o in good)]
    front.sort(key=cost)
    ax.plot([cost(r) for r in front], [err(r) for r in front], color="black", lw=0.8, ls=":", label="front")
    ax.set_xscale("log")
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.text(0.01, 1.03, "seed-to-seed spread of the reference", color="grey", fontsize=8,
            transform=ax.get_yaxis_transform())
    ax.axvline(1.0, color="grey", lw=0.8, ls="-.")
    ax.text(1.0, 0.02, " 10x real time", color="grey", fontsize=8, transform=ax.get_xaxis_transform(), va="bottom")
    what = "CPU" if cpu else "wall"
    ax.set_xlabel(f"{what} time per 10 us of simulated time [us] (= 10 / real-time factor)")
    ax.set_ylabel("error / seed-to-seed std of the reference  (max of fx, fy)")
    ax.set_title("loader_dem: run time against error, paper scene, one thread")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(f"{out_dir}/run_time_vs_error.png", dpi=120)
    print(f"wrote {out_dir}/run_time_vs_error.png")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "bench/results")
