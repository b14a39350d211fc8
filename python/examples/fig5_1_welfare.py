"""Fig. 5.1: social welfare of NE1/NE2, NE3 and (C, C) against k (b = 1.5, c = 1).

Usage: python fig5_1_welfare.py [OUT_DIR]   (default python/examples/out)
The curves come from the engine: NE3 and its welfare from the Nash solver,
checked against the closed forms (5.4) and (5.6); the dashed curve (not in
the thesis) is the welfare of the best correlated equilibrium (LP).
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal import games  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", default=os.path.join("python", "examples", "out"))
    ap.add_argument("--points", type=int, default=150)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    b, c = 1.5, 1.0
    ks = np.linspace(0.01, 1.5, args.points)
    s_pure, s_mixed, s_cc, s_ce = [], [], [], []
    for k in ks:
        m, _, closed = games.snowdrift(b, c, float(k))
        comps = games.nash_equilibria(m)
        mixed = [e for comp in comps for e in comp.extreme if 0.0 < e[0][0] < 1.0]
        x, y, (u, v) = mixed[0]
        assert abs(u + v - closed[1]) < 1e-9
        s_pure.append(closed[0])
        s_mixed.append(u + v)
        s_cc.append(games.welfare(b, c, float(k), 1.0, 1.0))
        s_ce.append(games.correlated_equilibrium(m)["welfare"])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ks, s_pure, label="NE$_1$, NE$_2$")
    ax.plot(ks, s_mixed, label="NE$_3$")
    ax.plot(ks, s_cc, label="(C, C)")
    ax.plot(ks, s_ce, "k--", lw=1, label="best correlated eq.")
    ax.axvline(0.5, color="grey", lw=0.5, ls=":")
    ax.set_xlabel("cooperation coefficient k")
    ax.set_ylabel("social welfare S")
    ax.set_title("Fig. 5.1: social welfare (b = 1.5, c = 1)")
    ax.legend()
    fig.tight_layout()
    path = os.path.join(args.out, "fig5_1_welfare.png")
    fig.savefig(path, dpi=120)
    print(path)


if __name__ == "__main__":
    main()
