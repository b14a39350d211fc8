"""Figs. 6.19-6.34: the statistical sweep of section 6.4.2. For each chosen
N (default N = 2, 6, 30: Figs. 6.19-6.30) the four quantities n_C/N, mean s,
n_B/N and the success rate against lambda, one curve per T/N; and with
--by-n, Figs. 6.31-6.34: the same against N for T = 0.1N and T = N.

Usage: python fig6_19_34_sweep.py [OUTDIR] [--ns 2,6,30] [--runs R] [--tasks K] [--by-n]
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from shoal.games import obstacle  # noqa: E402

QUANTITIES = (
    ("n_c_frac", "n_C / N"),
    ("mean_s", "mean s"),
    ("n_b_frac", "n_B / N"),
    ("success_rate", "success rate"),
)
FIRST_FIG = {2: 19, 6: 23, 30: 27}


def main(argv: list[str] | None = None) -> list[str]:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("outdir", nargs="?", default=os.path.join(os.path.dirname(__file__), "out"))
    ap.add_argument("--ns", default="2,6,30")
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--tasks", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--by-n", action="store_true", help="also Figs. 6.31-6.34 (all N, T = 0.1N and N)")
    args = ap.parse_args(argv)
    os.makedirs(args.outdir, exist_ok=True)
    ns = [int(x) for x in args.ns.split(",")]
    lams = obstacle.SWEEP_LAMBDAS
    tfs = obstacle.SWEEP_THRESHOLD_FRACS
    res = obstacle.sweep(ns, lams, tfs, tasks=args.tasks, runs=args.runs, seed=args.seed)
    print(f"sweep: {res['total_tasks']} tasks in {res['wall_seconds']:.2f} s")
    paths = []
    for i, n in enumerate(ns):
        fig, axes = plt.subplots(2, 2, figsize=(11, 8))
        first = FIRST_FIG.get(n)
        for q, ((key, label), ax) in enumerate(zip(QUANTITIES, axes.ravel())):
            for j, tf in enumerate(tfs):
                ax.errorbar(lams, res[key][i, :, j], yerr=res[key + "_ci95"][i, :, j], marker="o", ms=3,
                            capsize=2, label=f"T = {tf:.1f}N")
            ax.set_xlabel("lambda")
            ax.set_ylabel(label)
            title = f"Fig. 6.{first + q}" if first else "sweep"
            ax.set_title(f"{title}: {label}, N = {n}")
        axes[0, 0].legend(fontsize=6, ncol=2)
        fig.tight_layout()
        path = os.path.join(args.outdir, f"fig6_sweep_n{n}.png")
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    if args.by_n:
        ns_all = list(obstacle.SWEEP_N)
        r2 = obstacle.sweep(ns_all, lams, (0.1, 1.0), tasks=args.tasks, runs=args.runs, seed=args.seed)
        fig, axes = plt.subplots(2, 2, figsize=(11, 8))
        for q, ((key, label), ax) in enumerate(zip(QUANTITIES, axes.ravel())):
            for j, tf in enumerate((0.1, 1.0)):
                for li in (0, 4, 8):
                    ax.plot(ns_all, r2[key][:, li, j], marker="o", ms=3, ls="-" if j == 0 else "--",
                            label=f"T = {tf:g}N, lambda = {lams[li]:.1f}")
            ax.set_xlabel("N")
            ax.set_ylabel(label)
            ax.set_title(f"Fig. 6.{31 + q}: {label} vs N")
        axes[0, 0].legend(fontsize=6)
        fig.tight_layout()
        path = os.path.join(args.outdir, "fig6_31_34_by_n.png")
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    for p in paths:
        print(p)
    return paths


if __name__ == "__main__":
    main()
