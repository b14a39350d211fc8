"""Figs. 6.35-6.37: N = 10 fish with changed tasks (T = 0.1N for tasks
1-2000, 0.9N for 2001-4000, 0.1N after; errata 3), lambda = 0.1, 0.4, 0.9:
s_i, I_n, n_C (T in red), n_B (N - T in red) and the windowed success rate.

Usage: python fig6_35_37_changed_tasks.py [OUTDIR] [--tasks K] [--seed S]
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal.games import obstacle  # noqa: E402


def main(argv: list[str] | None = None) -> list[str]:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("outdir", nargs="?", default=os.path.join(os.path.dirname(__file__), "out"))
    ap.add_argument("--tasks", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    os.makedirs(args.outdir, exist_ok=True)
    paths = []
    for case in obstacle.changed_tasks():
        n, lam = case["n"], case["lam"]
        ev = obstacle.evolve(n, lam, segments=case["segments"], tasks=args.tasks, seed=args.seed)
        k = np.arange(1, args.tasks + 1)
        w = max(1, min(100, args.tasks // 10))
        win = np.convolve(ev["success"].astype(float), np.ones(w) / w, mode="same")
        fig, axes = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
        axes[0].plot(k, ev["personalities"], lw=0.6)
        axes[0].set_ylabel("s_i")
        axes[1].plot(k, ev["initiator"] + 1, ".", ms=1.5)
        axes[1].set_ylabel("I_n")
        axes[2].plot(k, ev["n_c"], lw=0.4)
        axes[2].plot(k, ev["threshold"], "r")
        axes[2].set_ylabel("n_C")
        axes[3].plot(k, ev["n_b"], lw=0.4)
        axes[3].plot(k, n - ev["threshold"], "r")
        axes[3].set_ylabel("n_B")
        axes[4].plot(k, win)
        axes[4].set_ylabel(f"success ({w}-task window)")
        axes[4].set_xlabel("task")
        fig.suptitle(f"Fig. {case['figure']}: N = {n}, changed tasks, lambda = {lam:g}")
        fig.tight_layout()
        path = os.path.join(args.outdir, f"fig6_{case['figure'].split('.')[1]}_changed_tasks.png")
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    for p in paths:
        print(p)
    return paths


if __name__ == "__main__":
    main()
