"""Fig. 5.2: flow patterns of the replicator dynamics (5.8) of the stage game (5.7).

Usage: python fig5_2_flow.py [OUT_DIR] [--resolution R] [--ks 0.1,0.3,...]

Ternary plots (ALLC bottom left, TFT bottom right, STFT top) coloured by the
speed |rho'| (blue slow, red fast, as the Dynamo package of the thesis),
with arrows of the direction field, trajectories, and the rest points from
the engine: black = stable (ESS, ES set or neutrally stable), white =
unstable; continua are drawn as thick lines. The thesis does not list its six
k; we take 0.1, 0.3 (0 < k < 2/5), 0.5, and 0.8, 1.2, 2.0 (k > 1/2).
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402
import numpy as np  # noqa: E402

from shoal import games  # noqa: E402


def panel(ax: "plt.Axes", k: float, resolution: int) -> "matplotlib.collections.Collection":
    a = games.stage_matrix(k=k)
    x, dx, speed = games.flow_grid(a, resolution)
    px, py = games.ternary(x)
    tri = mtri.Triangulation(px, py)
    shade = ax.tripcolor(tri, speed, shading="gouraud", cmap="jet")
    # Direction field on a coarser subset.
    step = max(1, resolution // 12)
    sel = [i for i, p in enumerate(x) if all(round(v * resolution) % step == 0 for v in p)]
    ux, uy = games.ternary(x[sel] + dx[sel])
    bx, by = games.ternary(x[sel])
    vx, vy = ux - bx, uy - by
    norm = np.hypot(vx, vy) + 1e-12
    ax.quiver(bx, by, vx / norm, vy / norm, color="k", scale=30, width=0.003, alpha=0.7)
    # A few trajectories.
    for x0 in ([0.6, 0.2, 0.2], [0.2, 0.6, 0.2], [0.3, 0.3, 0.4], [0.45, 0.45, 0.1], [0.1, 0.1, 0.8]):
        _, tr = games.replicator(a, x0, 60.0, 0.02, 5)
        tx, ty = games.ternary(tr)
        ax.plot(tx, ty, color="w", lw=0.8)
    for r in games.rest_points(a):
        if r.parent is not None and not r.nash:
            continue
        vx, vy = games.ternary(r.vertices)
        face = "k" if r.stable else "w"
        if r.kind == "point":
            ax.plot(vx, vy, "o", mfc=face, mec="k", ms=7, zorder=5)
        else:
            ax.plot(vx, vy, "-", color=face, lw=3, zorder=4, solid_capstyle="round")
            ax.plot(vx, vy, "-", color="k", lw=0.6, zorder=4)
    ax.plot([0, 1, 0.5, 0], [0, 0, np.sqrt(3) / 2, 0], "k-", lw=1)
    ax.text(-0.04, -0.06, "ALLC")
    ax.text(0.92, -0.06, "TFT")
    ax.text(0.45, np.sqrt(3) / 2 + 0.03, "STFT")
    ax.set_title(f"k = {k}")
    ax.set_aspect("equal")
    ax.axis("off")
    return shade


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", default=os.path.join("python", "examples", "out"))
    ap.add_argument("--resolution", type=int, default=60)
    ap.add_argument("--ks", default="0.1,0.3,0.5,0.8,1.2,2.0")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    ks = [float(v) for v in args.ks.split(",")]
    fig, axes = plt.subplots(2, 3, figsize=(13, 8.5))
    for ax, k, lab in zip(axes.flat, ks, "abcdef"):
        shade = panel(ax, k, args.resolution)
        ax.set_title(f"({lab}) k = {k}")
        fig.colorbar(shade, ax=ax, shrink=0.6, label="speed")
    fig.suptitle("Fig. 5.2: flow patterns of the stage game (5.7)")
    fig.tight_layout()
    path = os.path.join(args.out, "fig5_2_flow.png")
    fig.savefig(path, dpi=110)
    print(path)


if __name__ == "__main__":
    main()
