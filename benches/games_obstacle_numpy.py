"""NumPy reference of the obstacle game (thesis section 6.2.1), vectorised
over runs: the baseline the issue compares the Rust engine with.

Same model and same sampling law as `shoal_games::obstacle` (initiator by a
uniform against the cumulative personalities, follow iff uniform < 1 - s,
success iff uniform < f(n_C, T), eq. 6.4 for the initiator), one
`numpy.random.default_rng(seed)` stream for all runs of the point.

Usage: python games_obstacle_numpy.py N LAMBDA T_FRAC TASKS RUNS [SEED]
prints one JSON line: the means and tasks_per_second (one core).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np


def simulate(n: int, lam: float, threshold: float, tasks: int, runs: int,
             beta: float = 10.0, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    s = np.full((runs, n), 0.5)
    rows = np.arange(runs)
    f = 1.0 / (1.0 + np.exp(-beta * (np.arange(n + 1) - threshold)))
    sums = np.zeros(4)
    for _ in range(tasks):
        cum = np.cumsum(s, axis=1)
        target = rng.random(runs) * cum[:, -1]
        i = np.minimum((cum <= target[:, None]).sum(axis=1), n - 1)
        follow = rng.random((runs, n)) < (1.0 - s)
        follow[rows, i] = False
        n_c = 1 + follow.sum(axis=1)
        success = rng.random(runs) < f[n_c]
        s[rows, i] = lam * success + s[rows, i] * (1.0 - lam)
        sums[0] += n_c.sum()
        sums[1] += (s > 0.7).sum()
        sums[2] += success.sum()
        sums[3] += s.sum() / n
    total = tasks * runs
    return {
        "n_c": sums[0] / total,
        "n_b": sums[1] / total,
        "success_rate": sums[2] / total,
        "mean_s": sums[3] / total,
    }


def main(argv: list[str]) -> None:
    n, lam, tfrac, tasks, runs = int(argv[1]), float(argv[2]), float(argv[3]), int(argv[4]), int(argv[5])
    seed = int(argv[6]) if len(argv) > 6 else 0
    t0 = time.perf_counter()
    out = simulate(n, lam, tfrac * n, tasks, runs, seed=seed)
    dt = time.perf_counter() - t0
    out.update({"tasks": tasks * runs, "seconds": dt, "tasks_per_second": tasks * runs / dt})
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv)
