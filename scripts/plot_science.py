#!/usr/bin/python3
"""The scoop's science figures from one dem_run output folder (docs/science.md).

    scripts/plot_science.py RUN_DIR [--scene SCENE.yaml] [--set key=value ...]

Reads RUN_DIR/{summary.json,regions.csv,forces.csv} and writes
  fig4r_penetration_regions.png  discs at the end of the penetration coloured by region,
                                 the failure plane fitted at each X/L drawn from the tip
  fig8r_lift_regions.png         discs at the end of the lift coloured by region
scripts/plot_paper.py calls it after its own figures.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

# region 0 (other), 1, 2, 3
COLOURS = ["0.75", "tab:red", "tab:blue", "tab:olive"]
NAMES = {
    "penetration": ["other", "1: with the bucket", "2: moving up (failure plane)", "3: still"],
    "lift": ["other", "1: with the bucket", "2: sliding down to the bottom plate", "3: still"],
}


def read_regions(path):
    if not os.path.isfile(path):
        return None
    d = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    return np.atleast_1d(d) if d.size else None


def bucket_outline(shape, x, y, angle):
    q = np.asarray(shape, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack((x + c * q[:, 0] - s * q[:, 1], y + s * q[:, 0] + c * q[:, 1]))


def pose_at(forces, t):
    k = int(np.argmin(np.abs(forces["t"] - t)))
    return forces["bucket_x"][k], forces["bucket_y"][k], forces["bucket_angle"][k]


def fig_regions(run, summary, regions, forces, shape, phase, path):
    rows = regions[regions["phase"] == phase]
    if len(rows) == 0:
        return None
    info = (summary.get("regions") or {}).get(phase) or {}
    fig, ax = plt.subplots(figsize=(10, 5.5))
    dia = 2 * rows["radius"]
    discs = EllipseCollection(dia, dia, np.zeros(len(rows)), units="xy",
                              offsets=np.column_stack((rows["x"], rows["y"])),
                              offset_transform=ax.transData, cmap=ListedColormap(COLOURS),
                              edgecolors="k", linewidths=0.3, zorder=3)
    discs.set_array(rows["region"].astype(float))
    discs.set_clim(-0.5, 3.5)
    ax.add_collection(discs)
    t_to = info.get("t_to_s") or float(forces["t"][-1])
    ax.plot(*bucket_outline(shape, *pose_at(forces, t_to)).T, color="k", lw=2, zorder=5)
    if phase == "penetration":
        planes = summary.get("failure_plane") or []
        cmap = plt.get_cmap("magma")
        for n, p in enumerate(planes):
            if not p.get("found"):
                continue
            a = np.radians(p["angle_deg"])
            ln = max(p["length_m"], 0.02)
            x0, y0 = p["tip_x_m"], p["tip_y_m"]
            style = "-" if p.get("line") else ":"
            ax.plot([x0, x0 + ln * np.cos(a)], [y0, y0 + ln * np.sin(a)], style, lw=2,
                    color=cmap(0.2 + 0.6 * n / max(1, len(planes) - 1)), zorder=6,
                    label=f"failure plane X/L = {p['x_over_L']:.2f}: {p['angle_deg']:.1f} deg")
        fee = summary.get("earthmoving") or {}
        beta = fee.get("beta_deg") if fee.get("valid") else fee.get("smooth_beta_deg")
        if beta is not None and planes:
            x0, y0 = planes[-1]["tip_x_m"], planes[-1]["tip_y_m"]
            a = np.radians(beta)
            which = "FEE" if fee.get("valid") else "FEE, smooth blade"
            ax.plot([x0, x0 + 0.1 * np.cos(a)], [y0, y0 + 0.1 * np.sin(a)], "--", color="k", lw=1.2,
                    zorder=6, label=f"{which} failure angle {beta:.1f} deg")
        if not any(p.get("found") for p in planes):
            ax.text(0.02, 0.95, "failure plane not found: " + (planes[-1]["note"] if planes else "no penetration"),
                    transform=ax.transAxes, fontsize=8, va="top")
    counts = info.get("count", {})
    handles = [Patch(color=COLOURS[k], label=f"{NAMES[phase][k]} ({counts.get(str(k) if k else 'other', 0)})")
               for k in (1, 2, 3, 0)]
    h, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + ax.get_lines()[1:], loc="upper left", fontsize=8)
    pad = 0.02
    ax.set_xlim(min(rows["x"].min(), forces["bucket_x"].min() - 0.11) - pad, rows["x"].max() + pad)
    ax.set_ylim(rows["y"].min() - pad, max(rows["y"].max(), forces["bucket_y"].max() + 0.1) + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    s = summary.get("regions") or {}
    ax.set_title(f"Regions over the {phase} (still < {s.get('still_d')} d; with the bucket within "
                 f"{s.get('follow_d')} d or {s.get('follow_angle_deg')} deg), discs at the phase's end", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def draw(run, summary, forces, shape):
    regions = read_regions(os.path.join(run, "regions.csv"))
    if regions is None:
        print("plot_science: no regions in regions.csv; no region figures", file=sys.stderr)
        return []
    out = []
    for phase, name in (("penetration", "fig4r_penetration_regions.png"), ("lift", "fig8r_lift_regions.png")):
        p = fig_regions(run, summary, regions, forces, shape, phase, os.path.join(run, name))
        if p:
            out.append(p)
    return out


def main(argv):
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import plot_paper  # noqa: E402

    ap = plot_paper.argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--scene")
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args(argv)
    with open(os.path.join(a.run_dir, "summary.json")) as f:
        summary = json.load(f)
    scene = plot_paper.load_scene(plot_paper.find_scene(a.run_dir, summary, a.scene), a.set)
    forces = plot_paper.read_csv(os.path.join(a.run_dir, "forces.csv"))
    shape = (scene.get("bucket") or {}).get("shape", plot_paper.DEFAULT_SHAPE)
    for p in draw(a.run_dir, summary, forces, shape):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
