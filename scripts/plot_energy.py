#!/usr/bin/python3
"""The energy budget of one dem_run output folder (docs/science.md, "The energy budget").

    scripts/plot_energy.py RUN_DIR

Reads RUN_DIR/energy.csv (written when energy.track is on, dem_run's default)
and writes RUN_DIR/energy_budget.png: the bucket's cumulative work against
time, and where it went, stacked: the dissipations (normal dashpot,
tangential dashpot, Coulomb sliding, rolling, springs released, drag), the
sinks (sleep, removed discs), the change of the potential, kinetic and
elastic energy, and the residual. Slice values [J].
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    run = argv[1]
    path = os.path.join(run, "energy.csv")
    d = np.genfromtxt(path, delimiter=",", names=True)
    if d.size < 2:
        print(f"plot_energy: {path} has no rows (energy.track off?)", file=sys.stderr)
        return 1
    kinds = ("pair", "wall", "bucket")
    parts = [
        ("normal dashpot", sum(d[f"{k}_normal"] for k in kinds)),
        ("tangential dashpot", sum(d[f"{k}_tangential"] for k in kinds)),
        ("Coulomb sliding", sum(d[f"{k}_coulomb"] for k in kinds)),
        ("rolling", sum(d[f"{k}_rolling"] for k in kinds)),
        ("springs released", sum(d[f"{k}_released"] for k in kinds)),
        ("air drag", d["drag"]),
        ("sleep", d["sleep"]),
        ("removed discs", d["removed"]),
        ("potential gained", d["potential"] - d["potential"][0]),
        ("kinetic gained", d["kinetic"] - d["kinetic"][0]),
        ("elastic gained", d["elastic"] - d["elastic"][0]),
    ]
    parts = [(n, v) for n, v in parts if np.max(np.abs(v)) > 1e-6 * max(np.max(np.abs(d["bucket_work"])), 1e-300)]
    fig, ax = plt.subplots(figsize=(8, 5))
    t = d["t"]
    pos = [np.clip(v, 0, None) for _, v in parts]
    ax.stackplot(t, *pos, labels=[n for n, _ in parts], alpha=0.8)
    ax.plot(t, d["bucket_work"], "k-", lw=2, label="bucket work")
    ax.plot(t, d["residual"], "r--", lw=1.5, label="residual")
    last = d["residual"][-1] / d["bucket_work"][-1] if d["bucket_work"][-1] else float("nan")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("cumulative energy, slice [J]")
    ax.set_title(f"energy budget: residual {100 * last:.3f} % of the bucket's work")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = os.path.join(run, "energy_budget.png")
    fig.savefig(out, dpi=120)
    print(out)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except (OSError, ValueError, KeyError, IndexError, TypeError) as e:  # a missing or damaged input, named
        print("plot_energy.py %s: bad input: %s: %s" % (" ".join(sys.argv[1:]), type(e).__name__, e), file=sys.stderr)
        sys.exit(2)
