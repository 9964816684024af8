#!/usr/bin/python3
"""Draws the paper's figures from one dem_run output folder.

    scripts/plot_paper.py RUN_DIR [--scene SCENE.yaml] [--set key=value ...]

Reads RUN_DIR/{summary.json,forces.csv,particles.csv} and the scene (by
default the one named in summary.json, else config/paper.yaml) for the bucket
outline (bucket.shape) and the disc diameter (pile.diameter; used for every
disc unless particles.csv has a radius column `r`). Pass the same --set
overrides that were given to dem_run if they touch those keys.

Writes into RUN_DIR:
  fig3_penetration_snapshots.png   discs and bucket at 4 times, penetration
  fig4_penetration_trajectories.png particle paths during penetration
  fig5_force_vs_xl.png             resistive forces (bucket width) against X/L
  fig7_lift_snapshots.png          discs and bucket at 4 times, lift
  fig8_lift_trajectories.png       particle paths during the lift
  fig9_lift_force_vs_height.png    resistive forces (bucket width) against lift height
  fig4r_penetration_regions.png, fig8r_lift_regions.png   the regions (scripts/plot_science.py)

Resistive force = minus the force of the particles ON the bucket (forces.csv
fx_width, fy_width), so horizontal is positive when the pile resists the +x
push and vertical is positive when the load presses the bucket down.
The phase boundary is summary.json penetration_end_s.
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_SHAPE = [[0, 0], [-0.1, 0], [-0.1, 0.08], [-0.075, 0.095]]
SNAPSHOTS_PER_PHASE = 4


# ------------------------------------------------------------------ inputs
def load_scene(path, sets):
    """Scene YAML as a dict, with dem_run-style dotted --set overrides."""
    with open(path) as f:
        scene = yaml.safe_load(f) or {}
    for item in sets:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"plot_paper: --set needs key=value, got '{item}'")
        node = scene
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = yaml.safe_load(value)
    return scene


def find_scene(run_dir, summary, explicit):
    if explicit:
        return explicit
    named = summary.get("scene", "")
    for cand in (named, os.path.join(REPO, named), os.path.join(REPO, "config", "paper.yaml")):
        if cand and os.path.isfile(cand):
            return cand
    raise SystemExit("plot_paper: no scene file found; pass --scene")


def read_csv(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    if data.size == 0:
        raise SystemExit(f"plot_paper: {path} has no rows")
    return np.atleast_1d(data)


class Snapshots:
    """particles.csv as per-time arrays keyed by particle id."""

    def __init__(self, path):
        d = read_csv(path)
        self.times = np.unique(d["t"])
        order = np.lexsort((d["id"], d["t"]))
        d = d[order]
        starts = np.searchsorted(d["t"], self.times)
        ends = np.append(starts[1:], len(d))
        self.frames = [d[a:b] for a, b in zip(starts, ends)]

    def index_near(self, t):
        return int(np.argmin(np.abs(self.times - t)))

    def frame(self, k):
        return self.frames[k]

    def paths(self, k0, k1):
        """ids and (n_frames, n_ids, 2) positions for particles present in every frame k0..k1."""
        ids = set(self.frames[k0]["id"].astype(int))
        for k in range(k0 + 1, k1 + 1):
            ids &= set(self.frames[k]["id"].astype(int))
        ids = np.array(sorted(ids), dtype=int)
        xy = np.empty((k1 - k0 + 1, len(ids), 2))
        for n, k in enumerate(range(k0, k1 + 1)):
            f = self.frames[k]
            sel = np.isin(f["id"].astype(int), ids)
            xy[n, :, 0] = f["x"][sel]
            xy[n, :, 1] = f["y"][sel]
        return ids, xy


# ---------------------------------------------------------------- geometry
def bucket_outline(shape, x, y, angle):
    """Bucket outline in the pile frame; same transform as the engine's bucket_world."""
    q = np.asarray(shape, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack((x + c * q[:, 0] - s * q[:, 1], y + s * q[:, 0] + c * q[:, 1]))


def bucket_pose_at(forces, t):
    k = int(np.argmin(np.abs(forces["t"] - t)))
    if t <= forces["t"][0]:
        # forces.csv starts one interval after t = 0; step back along the motion.
        if len(forces) > 1:
            dt = forces["t"][1] - forces["t"][0]
            f = (forces["t"][0] - t) / dt
            return tuple(forces[c][0] - f * (forces[c][1] - forces[c][0])
                         for c in ("bucket_x", "bucket_y", "bucket_angle"))
        k = 0
    return forces["bucket_x"][k], forces["bucket_y"][k], forces["bucket_angle"][k]


def draw_environment(ax, ctx, frame0):
    floor_y = ctx["floor_y"]
    if ctx["walls_auto"]:
        back = float(np.max(frame0["x"])) + ctx["radius"]
        ax.plot([ctx["x_lo"], back, back], [floor_y, floor_y, floor_y + ctx["height"] * 1.3],
                color="0.3", lw=1.5, zorder=1)
    else:
        for wall in ctx["walls"]:
            w = np.asarray(wall, dtype=float)
            ax.plot(w[:, 0], w[:, 1], color="0.3", lw=1.5, zorder=1)


def draw_bucket(ax, ctx, pose, **kw):
    o = bucket_outline(ctx["shape"], *pose)
    style = dict(color="tab:red", lw=2.0, zorder=5)
    style.update(kw)
    ax.plot(o[:, 0], o[:, 1], **style)
    return o


def bucket_extent(shape, forces):
    """(x_min, x_max, y_max) of the bucket outline over every pose in forces.csv."""
    q = np.asarray(shape, dtype=float)
    c, s = np.cos(forces["bucket_angle"])[:, None], np.sin(forces["bucket_angle"])[:, None]
    x = forces["bucket_x"][:, None] + c * q[None, :, 0] - s * q[None, :, 1]
    y = forces["bucket_y"][:, None] + s * q[None, :, 0] + c * q[None, :, 1]
    return float(x.min()), float(x.max()), float(y.max())


def frame_limits(ctx, frame0):
    r = ctx["radius"]
    x_lo = ctx["x_lo"]
    x_hi = max(float(np.max(frame0["x"])), ctx["bucket_x_max"]) + 3 * r
    y_hi = max(ctx["floor_y"] + ctx["height"], ctx["bucket_y_max"]) + 4 * r
    return (x_lo, x_hi), (ctx["floor_y"] - 3 * r, y_hi)


def disc_diameters(frame, d):
    """Per-disc diameters [m]: particles.csv's radius column if it has one, else the scene's d."""
    for col in ("r", "radius"):
        if col in frame.dtype.names:
            return 2.0 * frame[col]
    return np.full(len(frame), d)


# ----------------------------------------------------------------- figures
def smooth(y, n):
    """Centred moving average over n samples (edges use the samples available)."""
    n = max(1, int(n))
    if n == 1 or len(y) < 2:
        return y.copy()
    k = np.ones(n)
    num = np.convolve(y, k, mode="same")
    den = np.convolve(np.ones_like(y), k, mode="same")
    return num / den


def force_panel(ax, x, fh, fv, window, xlabel):
    ax.plot(x, fh, color="tab:blue", lw=0.5, alpha=0.5)
    ax.plot(x, fv, color="tab:orange", lw=0.5, alpha=0.5)
    ax.plot(x, smooth(fh, window), color="tab:blue", lw=2.0, label="horizontal $-F_x$")
    ax.plot(x, smooth(fv, window), color="tab:orange", lw=2.0, label="vertical $-F_y$")
    ax.axhline(0.0, color="0.5", lw=0.7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("resistive force, bucket width [N]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")


def fig_force_vs_xl(ctx, forces, pen, path):
    window = ctx["smooth_samples"]
    f = forces[pen]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if len(f):
        force_panel(ax, f["x_over_L"], -f["fx_width"], -f["fy_width"], window, "X / L [-]")
        # The earthmoving equation's horizontal force, c (X/L)^2 (docs/science.md).
        fee = ctx.get("earthmoving") or {}
        xl = np.linspace(0, float(np.max(f["x_over_L"])), 100)
        for key, label, ls in (("horizontal_coefficient_N", "FEE, bucket friction", "--"),
                               ("smooth_horizontal_coefficient_N", "FEE, smooth blade", ":")):
            if fee.get(key) is not None:
                ax.plot(xl, fee[key] * xl ** 2, ls, color="k", lw=1.2,
                        label=f"{label} ($\\phi$ = {fee['phi_deg']:g} deg)")
        ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"Resistive forces during penetration (W = {ctx['width']:g} m; thin: "
                 f"{1000 * ctx['sample_dt']:g} ms means, thick: {1000 * window * ctx['sample_dt']:g} ms moving average)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


def fig_lift_force(ctx, forces, lift, path):
    window = ctx["smooth_samples"]
    f = forces[lift]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if len(f):
        h = f["bucket_y"] - ctx["pen_end_pose"][1]
        force_panel(ax, h, -f["fx_width"], -f["fy_width"], window, "lift height of the tip [m]")
    ax.set_title(f"Resistive forces during the lift (W = {ctx['width']:g} m; thin: "
                 f"{1000 * ctx['sample_dt']:g} ms means, thick: {1000 * window * ctx['sample_dt']:g} ms moving average)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


def fig_snapshots(ctx, snaps, forces, t0, t1, title, path, lift=False):
    times = np.linspace(t0, t1, SNAPSHOTS_PER_PHASE)
    frame0 = snaps.frame(0)
    xlim, ylim = frame_limits(ctx, frame0)
    aspect = (xlim[1] - xlim[0]) / (ylim[1] - ylim[0])
    rows = (SNAPSHOTS_PER_PHASE + 1) // 2
    panel_w = 6.0
    fig, axes = plt.subplots(rows, 2, figsize=(2 * panel_w + 1.2, rows * (0.8 * panel_w / aspect + 0.5) + 0.5),
                             sharex=True, sharey=True, squeeze=False)
    d = 2 * ctx["radius"]
    discs = None
    for ax, t in zip(axes.flat, times):
        k = snaps.index_near(t)
        f = snaps.frame(k)
        disp = ctx["x0"].displacement(f)
        dia = disc_diameters(f, d)
        discs = EllipseCollection(dia, dia, np.zeros(len(f)),
                                  units="xy", offsets=np.column_stack((f["x"], f["y"])),
                                  offset_transform=ax.transData, cmap="viridis",
                                  edgecolors="k", linewidths=0.3, zorder=3)
        discs.set_array(np.minimum(disp / d, ctx["disp_cap"]))
        discs.set_clim(0, ctx["disp_cap"])
        ax.add_collection(discs)
        draw_environment(ax, ctx, frame0)
        pose = bucket_pose_at(forces, snaps.times[k])
        draw_bucket(ax, ctx, pose)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect("equal")
        if lift:
            where = f"lift height {pose[1] - ctx['pen_end_pose'][1]:.3f} m"
        else:
            where = f"X/L = {max(0.0, pose[0] - ctx['toe_x']) / ctx['L']:.2f}"
        ax.set_title(f"t = {snaps.times[k]:.2f} s   tip ({pose[0]:.3f}, {pose[1]:.3f}) m   {where}",
                     fontsize=9)
    for ax in axes.flat[len(times):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    fig.suptitle(title + f" (discs to scale, mean d = {1000 * d:g} mm; bucket in red)", fontsize=10)
    fig.colorbar(discs, ax=axes, shrink=0.8, pad=0.02,
                 label=f"displacement since t = 0 / d [-] (capped at {ctx['disp_cap']:g})")
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


def fig_trajectories(ctx, snaps, forces, t0, t1, title, path):
    k0, k1 = snaps.index_near(t0), snaps.index_near(t1)
    frame0 = snaps.frame(0)
    xlim, ylim = frame_limits(ctx, frame0)
    aspect = (xlim[1] - xlim[0]) / (ylim[1] - ylim[0])
    fig, ax = plt.subplots(figsize=(10, 10 / aspect + 1.2))
    d = 2 * ctx["radius"]
    if k1 > k0:
        ids, xy = snaps.paths(k0, k1)
        disp = np.hypot(*(xy[-1] - xy[0]).T)
        order = np.argsort(disp)  # long paths drawn last, on top
        segs = [xy[:, i, :] for i in order]
        lc = LineCollection(segs, cmap="plasma", linewidths=1.2, zorder=3)
        lc.set_array(disp[order] / d)
        lc.set_clim(0, max(disp.max() / d, 1e-9))
        ax.add_collection(lc)
        ax.scatter(xy[-1, :, 0], xy[-1, :, 1], s=2, c="0.2", zorder=4, linewidths=0)
        fig.colorbar(lc, ax=ax, shrink=0.8, label="displacement over the phase / d [-]")
    draw_environment(ax, ctx, frame0)
    draw_bucket(ax, ctx, bucket_pose_at(forces, snaps.times[k0]), ls="--", lw=1.2)
    draw_bucket(ax, ctx, bucket_pose_at(forces, snaps.times[k1]))
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title}, t = {snaps.times[k0]:.2f} to {snaps.times[k1]:.2f} s "
                 "(dashed: bucket at start, solid: at end; dots: end positions)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


class Initial:
    """Initial positions by id, for displacement colouring."""

    def __init__(self, frame0):
        self.map = {int(i): (x, y) for i, x, y in zip(frame0["id"], frame0["x"], frame0["y"])}

    def displacement(self, frame):
        """Distance of each disc in `frame` from where it started [m] (0 if unknown)."""
        start = np.array([self.map.get(int(i), (x, y))
                          for i, x, y in zip(frame["id"], frame["x"], frame["y"])]).reshape(-1, 2)
        return np.hypot(frame["x"] - start[:, 0], frame["y"] - start[:, 1])


# -------------------------------------------------------------------- main
def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--scene", help="scene YAML (default: the one named in summary.json)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="the dem_run --set overrides that touch bucket.shape or pile.*")
    args = ap.parse_args(argv)
    run = args.run_dir

    with open(os.path.join(run, "summary.json")) as f:
        summary = json.load(f)
    scene = load_scene(find_scene(run, summary, args.scene), args.set)
    forces = read_csv(os.path.join(run, "forces.csv"))
    snaps = Snapshots(os.path.join(run, "particles.csv"))

    pile = scene.get("pile") or {}
    bucket = scene.get("bucket") or {}
    diameter = float(pile.get("diameter", 0.012))
    shape = bucket.get("shape", DEFAULT_SHAPE)
    t_pen = float(summary["penetration_end_s"])
    t_end = float(summary.get("sim_time_s", forces["t"][-1]))
    frame0 = snaps.frame(0)
    sample_dt = float(np.median(np.diff(forces["t"]))) if len(forces) > 1 else 1e-3
    bx_min, bx_max, by_max = bucket_extent(shape, forces)
    walls = scene.get("walls", "auto")
    ctx = dict(
        radius=0.5 * diameter,
        shape=shape,
        L=float(summary["bucket_bottom_length_L_m"]),
        width=float(summary["bucket_width_m"]),
        toe_x=float(summary["toe_x_m"]),
        floor_y=float(pile.get("floor_y", 0.0)),
        walls_auto=(walls == "auto" or walls is None),
        walls=walls if isinstance(walls, list) else [],
        height=float(np.max(frame0["y"])) + 0.5 * diameter - float(pile.get("floor_y", 0.0)),
        x_lo=min(bx_min, float(np.min(frame0["x"]))) - 2 * diameter,
        bucket_x_max=bx_max,
        bucket_y_max=by_max,
        sample_dt=sample_dt,
        smooth_samples=max(1, int(round(0.05 / sample_dt))),  # 50 ms
        x0=Initial(frame0),
        disp_cap=5.0,
        earthmoving=summary.get("earthmoving"),
    )
    ctx["pen_end_pose"] = bucket_pose_at(forces, t_pen)
    pen = forces["t"] <= t_pen + 1e-9
    lift = ~pen

    out = {}
    out["fig3"] = os.path.join(run, "fig3_penetration_snapshots.png")
    fig_snapshots(ctx, snaps, forces, 0.0, min(t_pen, t_end), "Behaviour of particles, penetration", out["fig3"])
    out["fig4"] = os.path.join(run, "fig4_penetration_trajectories.png")
    fig_trajectories(ctx, snaps, forces, 0.0, min(t_pen, t_end), "Particle paths, penetration", out["fig4"])
    out["fig5"] = os.path.join(run, "fig5_force_vs_xl.png")
    fig_force_vs_xl(ctx, forces, pen, out["fig5"])
    if t_end > t_pen:
        out["fig7"] = os.path.join(run, "fig7_lift_snapshots.png")
        fig_snapshots(ctx, snaps, forces, t_pen, t_end, "Behaviour of particles, lift", out["fig7"],
                      lift=True)
        out["fig8"] = os.path.join(run, "fig8_lift_trajectories.png")
        fig_trajectories(ctx, snaps, forces, t_pen, t_end, "Particle paths, lift", out["fig8"])
        out["fig9"] = os.path.join(run, "fig9_lift_force_vs_height.png")
        fig_lift_force(ctx, forces, lift, out["fig9"])
    else:
        print(f"plot_paper: the run ends at {t_end:g} s, before the lift starts at {t_pen:g} s; "
              "no lift figures", file=sys.stderr)
    # The regions and the failure plane (scripts/plot_science.py).
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    try:
        import plot_science  # noqa: E402
    except ImportError as e:
        print(f"plot_paper: no region figures ({e})", file=sys.stderr)
    else:
        for k, p in enumerate(plot_science.draw(run, summary, forces, shape)):
            out[f"regions{k}"] = p
    for p in out.values():
        print(p)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except (OSError, ValueError, KeyError, IndexError, TypeError) as e:  # a missing or damaged input, named
        print("plot_paper.py %s: bad input: %s: %s" % (" ".join(sys.argv[1:]), type(e).__name__, e), file=sys.stderr)
        sys.exit(2)
