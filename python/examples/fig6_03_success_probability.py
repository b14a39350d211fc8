"""Fig. 6.3: the probability of success f(n_C, T) of eq. (6.2) for several
beta, N = 5, T = 2.5.

Usage: python fig6_03_success_probability.py [OUTDIR]
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal.games import obstacle  # noqa: E402


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("outdir", nargs="?", default=os.path.join(os.path.dirname(__file__), "out"))
    args = ap.parse_args(argv)
    os.makedirs(args.outdir, exist_ok=True)
    n, t = 5, 2.5
    x = np.linspace(0, n, 501)
    fig, ax = plt.subplots(figsize=(6, 4))
    for beta in (0.0, 1.0, 2.0, 5.0, 10.0, 100.0):
        ax.plot(x, obstacle.success_probability(x, t, beta), label=f"beta = {beta:g}")
    k = np.arange(0, n + 1)
    ax.plot(k, obstacle.success_probability(k, t, obstacle.BETA), "ko", label="integer n_C, beta = 10")
    ax.axvline(t, color="r", lw=0.8, ls="--")
    ax.set_xlabel("n_C")
    ax.set_ylabel("f(n_C, T)")
    ax.set_title("Fig. 6.3: probability of success, N = 5, T = 2.5")
    ax.legend(fontsize=8)
    path = os.path.join(args.outdir, "fig6_03_success_probability.png")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(path)
    return path


if __name__ == "__main__":
    main()
