"""Fig. 4.6: two simulated robotic fish (3-joint CPGs, eq. 4.9) reaching antiphase.

Usage: python fig4_6_coupled_cpgs.py [OUT_DIR] [--t-end T]
omega = 4.69 rad/s, R = (0.26, 0.44, 0.52), biases (-1.33, -1.85),
alpha = beta = 8.72/s, mu = 4.36/s, gamma = 1.5/s, first-joint phases 2.79
and 2.88 rad, coupling on at t = 2 s. Upper panel: the six joint angles;
middle: the six phases mod 2 pi; lower: the first-joint phase difference,
which converges to pi. Writes fig4_6_coupled_cpgs.png.
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal import formation  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", default=os.path.join("python", "examples", "out"))
    ap.add_argument("--t-end", type=float, default=20.0)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    pair = formation.graph_from_neighbor_lists([[2], [1]])
    t, phi, y = formation.coupled_cpgs(pair, [2.79, 2.88], args.t_end)
    fig, (a0, a1, a2) = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for i in range(2):
        for m in range(3):
            a0.plot(t, y[:, i, m], lw=0.8, ls="-" if i == 0 else "--", label=f"fish {i + 1} joint {m + 1}")
            a1.plot(t, np.mod(phi[:, i, m], 2 * np.pi), lw=0.6, ls="-" if i == 0 else "--")
    a0.set_ylabel("joint angle (rad)")
    a0.legend(ncol=3, fontsize=7)
    a0.set_title("Fig. 4.6: two coupled CPG fish (eq. 4.9), coupling on at t = 2 s")
    a1.set_ylabel(r"$\phi_{im}\ \mathrm{mod}\ 2\pi$")
    d = np.mod(phi[:, 0, 0] - phi[:, 1, 0], 2 * np.pi)
    a2.plot(t, d, color="C3")
    a2.axhline(np.pi, color="k", ls="--", lw=0.8)
    a2.axvline(2.0, color="grey", ls=":", lw=0.8)
    a2.set_ylabel(r"$(\phi_{11} - \phi_{21})\ \mathrm{mod}\ 2\pi$")
    a2.set_xlabel("t (s)")
    fig.tight_layout()
    path = os.path.join(args.out, "fig4_6_coupled_cpgs.png")
    fig.savefig(path, dpi=120)
    print(f"final |dphi_1 - pi|: {abs(d[-1] - np.pi):.3e}")
    print(path)


if __name__ == "__main__":
    main()
