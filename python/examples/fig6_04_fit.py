"""Fig. 6.4: eq. (6.2) fitted to the success rates of Table 6.1 at beta = 10
(Table 6.2), plus the goodness of fit as a function of beta (section 6.3.2).

Usage: python fig6_04_fit.py [OUTDIR]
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
    ap.add_argument("--beta", type=float, default=obstacle.BETA)
    args = ap.parse_args(argv)
    os.makedirs(args.outdir, exist_ok=True)
    tables = obstacle.table_6_1()
    fits = obstacle.fit_table(tables, args.beta)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.linspace(0.5, 6.5, 400)
    for (label, n_c, rates), f, c in zip(tables, fits, ("C0", "C1", "C2")):
        ax.plot(n_c, rates, "o", color=c, label=f"{label} (data)")
        ax.plot(x, obstacle.success_probability(x, f["T"], args.beta), color=c,
                label=f"fit T = {f['T']:.3f}, SSE = {f['sse']:.2e}")
    ax.set_xlabel("n_C")
    ax.set_ylabel("success rate")
    ax.set_title(f"Fig. 6.4: fit of eq. (6.2) to Table 6.1, beta = {args.beta:g}")
    ax.legend(fontsize=7)
    betas = np.linspace(4, 20, 65)
    g = obstacle.goodness_vs_beta(betas, tables)
    for k, (label, _, _) in enumerate(tables):
        ax2.semilogy(betas, g["rmse"][:, k], label=label)
    ax2.axhline(1e-3, color="r", ls="--", lw=0.8, label="RMSE = 0.001")
    b = obstacle.min_acceptable_beta(1e-3, 1.0, 50.0, tables)
    if b is not None:
        ax2.axvline(b, color="k", ls=":", lw=0.8, label=f"worst RMSE < 0.001 for beta >= {b:.2f}")
    ax2.set_xlabel("beta")
    ax2.set_ylabel("RMSE of the fit")
    ax2.set_title("goodness of fit vs beta")
    ax2.legend(fontsize=7)
    path = os.path.join(args.outdir, "fig6_04_fit.png")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(path)
    return path


if __name__ == "__main__":
    main()
