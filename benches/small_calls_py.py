#!/usr/bin/env python3
"""Wall clock of small native calls from Python (issue 16: "a `fermi_sweep` or
obstacle `run` of 10 tasks returns in under 1 ms wall").

    .venv/bin/python benches/small_calls_py.py [--calls N] [--threads T]

Times N single calls of each case (wall clock per call, garbage collection
on as in real use) and prints the median, the 90th percentile and the
maximum in microseconds, the CPU model, its vector extensions and the load
average. The cases are the smallest useful runs of the long-running entry
points that release the GIL, run on the native thread pool and poll for
Ctrl-C: `shoal.games.obstacle.run` of 10 tasks (1 and 10 runs),
`shoal.games.obstacle.sweep` of one point of 10 tasks, and
`shoal.games.ch5.fermi_sweep` of 10 runs (10 stage games each, and until
absorption). `--threads T` passes `threads=T` to the obstacle calls (default: None,
every core; `fermi_sweep` takes `threads` only for a distributed sweep and
always runs on the whole pool here).
Needs the installed wheel (scripts/test-all builds it).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Callable, List, Optional, Tuple


def cpu() -> str:
    model, flags = "unknown CPU", set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name") and model == "unknown CPU":
                    model = line.split(":", 1)[1].strip()
                elif line.startswith("flags") and not flags:
                    flags = set(line.split(":", 1)[1].split())
    except OSError:
        pass
    ext = ", ".join(f"{x} {'yes' if x in flags else 'no'}" for x in ("avx2", "avx512f", "fma"))
    return f"{model} ({os.cpu_count()} cores; {ext})"


def cases(threads: Optional[int]) -> List[Tuple[str, Callable[[], object]]]:
    from shoal.games import ch5, obstacle

    return [
        ("obstacle.run(tasks=10, runs=1)", lambda: obstacle.run(tasks=10, runs=1, threads=threads)),
        ("obstacle.run(tasks=10, runs=10)", lambda: obstacle.run(tasks=10, runs=10, threads=threads)),
        (
            "obstacle.sweep(ns=[10], lambdas=[0.9], threshold_fracs=[0.4], tasks=10, runs=1)",
            lambda: obstacle.sweep(
                ns=[10], lambdas=[0.9], threshold_fracs=[0.4], tasks=10, runs=1,
                threads=threads, progress=False,
            ),
        ),
        (
            "ch5.fermi_sweep(etas=[1.6], runs=10, fixed_games=10)",
            lambda: ch5.fermi_sweep(etas=[1.6], runs=10, fixed_games=10, progress=False),
        ),
        (
            "ch5.fermi_sweep(etas=[1.6], runs=10)  [until absorption]",
            lambda: ch5.fermi_sweep(etas=[1.6], runs=10, progress=False),
        ),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=500, help="timed calls per case (default 500)")
    ap.add_argument("--threads", type=int, default=None, help="threads= of every call (default: None)")
    args = ap.parse_args()
    if args.calls < 1:
        ap.error("--calls must be at least 1")
    print(f"CPU: {cpu()}; load average before: {os.getloadavg()[0]:.2f}; threads={args.threads}")
    print(f"{args.calls} calls per case; wall clock per call in us:")
    print("| call | median | p90 | max |")
    print("|---|---|---|---|")
    for name, fn in cases(args.threads):
        for _ in range(5):
            fn()
        wall = []
        for _ in range(args.calls):
            t0 = time.perf_counter()
            fn()
            wall.append((time.perf_counter() - t0) * 1e6)
        wall.sort()
        p90 = wall[min(len(wall) - 1, int(0.9 * len(wall)))]
        print(f"| {name} | {statistics.median(wall):.0f} | {p90:.0f} | {wall[-1]:.0f} |")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
