#!/usr/bin/python3
"""Draws bench/results/batch.png from batch.csv (batch_bench).

    bench/plot_batch.py [RESULTS_DIR]

Candidate-seconds per wall second (left) and per CPU second of the workers
(right: what one idle core gives) against K, for each profile, prefix
sharing on and off, 1 and 2 threads, with the planning target of 50.
"""
import csv
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
    rows = [r for r in csv.DictReader(open(os.path.join(d, "batch.csv"))) if r.get("grid", "paper") == "paper"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.4), sharey=True)
    colours = {"default": "C0", "fast": "C3"}
    for ax, col, what in ((axes[0], "candidate_seconds_per_wall_second", "per wall second"),
                          (axes[1], "candidate_seconds_per_cpu_second", "per CPU second of the workers")):
        for profile in dict.fromkeys(r["profile"] for r in rows):
            for share, ls in (("1", "-"), ("0", ":")):
                for th, marker in (("1", "o"), ("2", "s")):
                    r = [x for x in rows if x["profile"] == profile and x["share_prefixes"] == share
                         and float(x.get("share_tolerance") or 0) == 0
                         and x["threads"] == th]
                    if not r:
                        continue
                    ax.plot([int(x["K"]) for x in r], [float(x[col]) for x in r], ls, marker=marker,
                            color=colours.get(profile, "k"), alpha=1.0 if th == "2" else 0.55,
                            label=f"{profile}, sharing {'on' if share == '1' else 'off'}, {th} thread(s)")
        ax.axhline(50, color="k", ls="--", lw=0.8, label="planning target (K = 16, 2 cores, wall)")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("candidates K")
        ax.set_title(f"candidate-seconds {what}", fontsize=9)
    axes[0].set_ylabel("candidate-seconds simulated per second")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=3)
    fig.suptitle("predict_batch on the settled paper pile (bench/results/batch.md)", fontsize=10)
    fig.tight_layout(rect=(0, 0.17, 1, 1))
    fig.savefig(os.path.join(d, "batch.png"), dpi=110)


if __name__ == "__main__":
    main()
