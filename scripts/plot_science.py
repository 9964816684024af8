#!/usr/bin/python3
"""The scoop's science figures from one dem_run output folder (docs/science.md).

    scripts/plot_science.py RUN_DIR [--scene SCENE.yaml] [--set key=value ...]

Reads RUN_DIR/{summary.json,regions.csv,forces.csv} and writes
  fig4r_penetration_regions.png  discs at the end of the penetration coloured by region,
                                 the failure plane fitted at each X/L drawn from the tip
  fig8r_lift_regions.png         discs at the end of the lift coloured by region
scripts/plot_paper.py calls it after its own figures.

    scripts/plot_science.py --compare OUT_DIR LABEL_A BAND_DIR_A LABEL_B BAND_DIR_B

draws two scripts/ensemble_band.py outputs side by side (docs/science.md):
  compare_band.png     per bin, the mean force and the 10-90 % band width of each
                       (penetration against X/L, lift against the lift height)
  compare_regions.png  each seed's region counts per phase, for each
  compare.md           the numbers side by side (from band.json and each seed's summary.json)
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


def compare(out_dir, runs):
    """runs: [(label, band.json dict), ...]: band width and region counts side by side."""
    os.makedirs(out_dir, exist_ok=True)
    colours = ["tab:blue", "tab:orange", "tab:green"]
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    for ax, phase, key, xlabel in ((axes[0], "penetration", "x_over_L", "X / L [-]"),
                                   (axes[1], "lift", "lift_height_m", "lift height of the tip [m]")):
        for (label, b), col in zip(runs, colours):
            rows = [r for r in b[phase] if "mean_N" in r]
            xc = [0.5 * (r[f"{key}_from"] + r[f"{key}_to"]) for r in rows]
            n = len(b["seeds"])
            ax.plot(xc, [r["band_width_N"] for r in rows], color=col, lw=2,
                    label=f"{label}: band width p90 - p10 ({n} seeds)")
            ax.plot(xc, [r["mean_N"] for r in rows], color=col, lw=1, ls="--", label=f"{label}: mean force")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("horizontal resistive force, bucket width [N]")
        ax.set_title(f"{phase}: 10-90 % band width and mean per bin", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    band_png = os.path.join(out_dir, "compare_band.png")
    fig.savefig(band_png, dpi=120, bbox_inches="tight")
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    keys = ["1", "2", "3", "other"]
    for ax, phase in zip(axes, ("penetration", "lift")):
        ticks, labels, x = [], [], 0.0
        for (label, b), col in zip(runs, colours):
            for sc in b.get("seed_science", []):
                c = (sc.get("regions") or {}).get(phase) or {}
                bottom = 0
                for k, colour in zip(keys, [COLOURS[1], COLOURS[2], COLOURS[3], COLOURS[0]]):
                    v = c.get(k, 0)
                    ax.bar(x, v, bottom=bottom, color=colour, edgecolor=col, width=0.8)
                    bottom += v
                ticks.append(x)
                labels.append(f"{label}\nseed {sc['seed']}")
                x += 1
            x += 0.8
        ax.set_xticks(ticks)
        ax.set_xticklabels(labels, fontsize=6)
        ax.set_ylabel("discs")
        ax.set_title(f"regions over the {phase}, per seed", fontsize=9)
        ax.legend(handles=[Patch(color=COLOURS[k], label=NAMES[phase][k]) for k in (1, 2, 3, 0)], fontsize=7,
                  loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    fig.tight_layout()
    reg_png = os.path.join(out_dir, "compare_regions.png")
    fig.savefig(reg_png, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return [band_png, reg_png]


def fmt_counts(c):
    return "/".join(str(c.get(k, 0)) for k in ("1", "2", "3", "other")) if c else "-"


def ratio_range(band_dir, seeds, lo, hi):
    """Seed-mean DEM / FEE (smooth blade) per X/L bin within [lo, hi): min - max over the bins."""
    per_bin = {}
    for seed in seeds:
        path = os.path.join(band_dir, f"seed_{seed}", "summary.json")
        if not os.path.isfile(path):
            continue
        with open(path) as f:
            e = json.load(f).get("earthmoving") or {}
        for b in e.get("bins", []):
            if lo - 1e-9 <= b["x_over_L_from"] and b["x_over_L_to"] <= hi + 1e-9 and b.get("samples"):
                per_bin.setdefault(round(b["x_over_L_from"], 6), []).append(b["ratio_dem_fee_smooth"])
    means = [float(np.mean(v)) for v in per_bin.values() if v]
    return f"{min(means):.2f} - {max(means):.2f}" if means else "-"


def compare_table(runs, dirs):
    def col(label, b, d):
        sc = b.get("seed_science", [])
        seeds = b["seeds"]
        num = lambda k: np.array([x[k] for x in sc if x.get(k) is not None], dtype=float)  # noqa: E731
        sl, pf, dl = num("realized_slope_deg"), num("packing_fraction"), num("D_over_L")
        planes = [x["failure_plane_end"] for x in sc]
        found = [p for p in planes if p.get("found")]
        plane = (", ".join(f"{p['angle_deg']:.1f} deg ({'line' if p['line'] else 'not a line'}, rms "
                           f"{1000 * p['residual_m']:.0f} mm)" for p in found) if found else "none") + \
            f" ({len(found)} of {len(planes)} seeds found one)"
        fee = num("fee_beta_deg")
        smooth, rankine = num("fee_smooth_beta_deg"), num("rankine_beta_deg")
        pen = [r for r in b["penetration"] if "band_width_N" in r]
        peak = max(pen, key=lambda r: r["band_width_N"]) if pen else None
        return [
            f"{sl.mean():.1f} +- {sl.std(ddof=1) if len(sl) > 1 else 0:.1f} deg, {pf.mean():.3f}",
            f"{dl.mean():.2f}",
            ", ".join(fmt_counts((x["regions"] or {}).get("penetration")) for x in sc),
            ", ".join(fmt_counts((x["regions"] or {}).get("lift")) for x in sc),
            plane,
            f"{fee.mean():.1f} deg" if len(fee) == len(sc) and len(fee) else
            (f"no wedge ({len(sc) - len(fee)} of {len(sc)} seeds)" if len(sc) else "-"),
            f"{smooth.mean():.1f} deg; {rankine.mean():.1f} deg" if len(smooth) else "-",
            ratio_range(d, seeds, 0.2, 1.0),
            ratio_range(d, seeds, 1.0, 1.3),
            f"{b['penetration_mean_band_width_N']:.1f} N; {100 * b['penetration_band_width_over_mean']:.0f} %",
            f"{b['lift_mean_band_width_N']:.1f} N; {100 * b['lift_band_width_over_mean']:.0f} %",
            (f"{peak['band_width_N']:.1f} N at X/L {peak['x_over_L_from']:.2f} - {peak['x_over_L_to']:.2f}"
             if peak else "-"),
        ]
    names = ["realized slope (seed mean +- sd), packing fraction", "D/L (seed mean)",
             "penetration regions 1 / 2 / 3 / other, per seed", "lift regions 1 / 2 / 3 / other, per seed",
             "failure plane at the penetration's end", "FEE beta with the bucket's friction (seed mean)",
             "FEE beta smooth blade; Rankine 45 - phi/2", "DEM / FEE smooth, X/L 0.2 - 1.0 bins (seed means)",
             "DEM / FEE smooth, X/L 1.0 - 1.3 bins", "band width p90 - p10, penetration (mean over bins; / mean force)",
             "band width, lift", "widest penetration bin"]
    cols = [col(label, b, d) for (label, b), d in zip(runs, dirs)]
    lines = ["| | " + " | ".join(f"{label} ({len(b['seeds'])} seeds)" for label, b in runs) + " |",
             "|---|" + "---|" * len(runs)]
    for i, n in enumerate(names):
        lines.append(f"| {n} | " + " | ".join(c[i] for c in cols) + " |")
    return "\n".join(lines) + "\n"


def main(argv):
    if argv and argv[0] == "--compare":
        if len(argv) < 4 or (len(argv) - 2) % 2:
            raise SystemExit("usage: plot_science.py --compare OUT_DIR LABEL BAND_DIR [LABEL BAND_DIR ...]")
        runs = []
        for label, d in zip(argv[2::2], argv[3::2]):
            with open(os.path.join(d, "band.json")) as f:
                runs.append((label, json.load(f)))
        for p in compare(argv[1], runs):
            print(p)
        md = os.path.join(argv[1], "compare.md")
        with open(md, "w") as f:
            f.write(compare_table(runs, argv[3::2]))
        print(md)
        return 0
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
    try:
        sys.exit(main(sys.argv[1:]))
    except (OSError, ValueError, KeyError, IndexError, TypeError) as e:  # a missing or damaged input, named
        print("plot_science.py %s: bad input: %s: %s" % (" ".join(sys.argv[1:]), type(e).__name__, e), file=sys.stderr)
        sys.exit(2)
