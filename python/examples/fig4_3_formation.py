"""Fig. 4.3: a diamond formation with its neighbour edges (section 4.2.1).

Usage: python fig4_3_formation.py [OUT_DIR] [--columns 2,3,4,3,2]
Fish are drawn at their lattice positions (front column on the left, the
swimming direction to the left), labelled 1..n front to back and left to
right (section 4.2.2). Same-column neighbours are joined by grey two-way
edges; each fish's front-left neighbour by a blue arrow pointing to the
listening fish (edge (i, j): i in N_j). Writes fig4_3_formation.png.
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from shoal import formation  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", default=os.path.join("python", "examples", "out"))
    ap.add_argument("--columns", default="2,3,4,3,2")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    f = formation.diamond([int(x) for x in args.columns.split(",")])
    pos = f.positions()
    cols = f.column_of()
    nb = f.neighbors()
    g = f.graph()
    fig, ax = plt.subplots(figsize=(7, 6))
    # Swimming to the left (-x), a fish's left side is at the bottom of the page.
    xy = [(2.0 * c, 0.5 * y) for c, y in pos]
    for j, lst in enumerate(nb):
        for i1 in lst:
            i = i1 - 1
            (x0, y0), (x1, y1) = xy[i], xy[j]
            if cols[i] == cols[j]:
                ax.plot([x0, x1], [y0, y1], color="0.6", lw=2, zorder=1)
            else:
                ax.annotate("", xy=(x1, y1), xytext=(x0, y0), arrowprops=dict(arrowstyle="-|>", color="C0", lw=1.5, shrinkA=13, shrinkB=13, mutation_scale=15), zorder=1)
    for k, (x, y) in enumerate(xy):
        ax.scatter([x], [y], s=500, color="C1", zorder=2)
        ax.text(x, y, str(k + 1), ha="center", va="center", fontsize=10, zorder=3)
    ax.set_title(
        f"Formation {args.columns}: {len(f)} fish, spanning tree: {g.has_spanning_tree()}, roots {g.root_set()}"
    )
    ax.set_xlabel("column (front = 0, swimming direction to the left)")
    ax.set_aspect("equal")
    ax.set_xticks([2.0 * c for c in range(max(cols) + 1)], [str(c) for c in range(max(cols) + 1)])
    ax.set_yticks([])
    fig.tight_layout()
    path = os.path.join(args.out, "fig4_3_formation.png")
    fig.savefig(path, dpi=120)
    print(path)


if __name__ == "__main__":
    main()
