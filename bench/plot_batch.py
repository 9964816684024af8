#!/usr/bin/python3
"""Draws bench/results/batch.png from batch.csv (batch_bench).

    bench/plot_batch.py [RESULTS_DIR]

Candidate-seconds per wall second (and per CPU second, what one idle core
gives) against K, for 1 and 2 threads, with the planning target of 50.
"""
import csv
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
    rows = list(csv.DictReader(open(os.path.join(d, "batch.csv"))))
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for th, style in (("1", "o-"), ("2", "s-")):
        r = [x for x in rows if x["threads"] == th]
        ks = [int(x["K"]) for x in r]
        ax.plot(ks, [float(x["candidate_seconds_per_wall_second"]) for x in r], style,
                label=f"{th} thread(s), per wall second")
        if "candidate_seconds_per_cpu_second" in r[0]:
            ax.plot(ks, [float(x["candidate_seconds_per_cpu_second"]) for x in r], style, alpha=0.4,
                    label=f"{th} thread(s), per CPU second")
    ax.axhline(50, color="r", ls="--", label="planning target (K = 16, 2 cores)")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("candidates K")
    ax.set_ylabel("candidate-seconds simulated per second")
    ax.set_title("predict_batch on the settled paper pile (bench/results/batch.md)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "batch.png"), dpi=110)


if __name__ == "__main__":
    main()
