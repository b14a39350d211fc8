"""Figs. 6.13-6.18: a group of N = 10 fish with fixed tasks (T = 0.1N, 0.4N,
0.9N; lambda = 0.4, 0.9): the personalities s_i, the initiator I_n, n_C
(T in red), n_B (N - T in red), the running success rate and the per-fish
role percentages.

Usage: python fig6_13_18_fixed_tasks.py [OUTDIR] [--tasks K] [--seed S] [--figures 6.13,6.14]
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shoal.games import obstacle  # noqa: E402


def draw(case: dict, tasks: int, seed: int, outdir: str) -> str:
    n, lam, t = case["n"], case["lam"], case["threshold"]
    ev = obstacle.evolve(n, lam, t, tasks=tasks, seed=seed)
    k = np.arange(1, tasks + 1)
    fig, axes = plt.subplots(6, 1, figsize=(9, 13), sharex=False)
    axes[0].plot(k, ev["personalities"], lw=0.6)
    axes[0].set_ylabel("s_i")
    axes[1].plot(k, ev["initiator"] + 1, ".", ms=1.5)
    axes[1].set_ylabel("I_n")
    axes[2].plot(k, ev["n_c"], lw=0.4)
    axes[2].axhline(t, color="r")
    axes[2].set_ylabel("n_C")
    axes[3].plot(k, ev["n_b"], lw=0.4)
    axes[3].axhline(n - t, color="r")
    axes[3].set_ylabel("n_B")
    axes[4].plot(k, np.cumsum(ev["success"]) / k)
    axes[4].set_ylabel("success rate")
    axes[4].set_xlabel("task")
    pct = ev["role_percent"]
    idx = np.arange(1, n + 1)
    axes[5].bar(idx - 0.25, pct[:, 0], 0.25, label="initiator")
    axes[5].bar(idx, pct[:, 1], 0.25, label="follower")
    axes[5].bar(idx + 0.25, pct[:, 2], 0.25, label="free-rider")
    axes[5].set_xlabel("fish")
    axes[5].set_ylabel("% of tasks")
    axes[5].legend(fontsize=7)
    fig.suptitle(f"Fig. {case['figure']}: N = {n}, T = {t:g}, lambda = {lam:g}")
    fig.tight_layout()
    path = os.path.join(outdir, f"fig6_{case['figure'].split('.')[1]}_fixed_tasks.png")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> list[str]:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("outdir", nargs="?", default=os.path.join(os.path.dirname(__file__), "out"))
    ap.add_argument("--tasks", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--figures", default="6.13,6.14,6.15,6.16,6.17,6.18")
    args = ap.parse_args(argv)
    os.makedirs(args.outdir, exist_ok=True)
    wanted = set(args.figures.split(","))
    paths = [draw(c, args.tasks, args.seed, args.outdir) for c in obstacle.fixed_tasks() if c["figure"] in wanted]
    for p in paths:
        print(p)
    return paths


if __name__ == "__main__":
    main()
