#!/usr/bin/env python3
"""Benchmark of shoal.distributed (issue 17): the thesis sweep in process
and on a real Dask cluster (`dask scheduler` + 1 or 2 `dask worker`
processes of one thread on 127.0.0.1), the overhead per unit, the unit
size that keeps it under 5 %, and a projection for a 10^12-task study.

    .venv/bin/python benches/dask_sweep.py [--quick] [--out FILE.json]

Needs the installed wheel (scripts/test-all builds it) and dask,
distributed, pyarrow. Prints a Markdown table (for docs/performance.md)
and writes the raw figures as JSON with --out. Every distributed result
is checked against the in-process one bit for bit before it is timed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np

import shoal
import shoal.distributed as sd
from shoal.games import obstacle

DASK = str(Path(sys.executable).parent / "dask")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Cluster:
    """A scheduler and `workers` single-threaded worker processes."""

    def __init__(self, workers: int, tmp: Path) -> None:
        from distributed import Client

        port = free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                        "--no-dashboard"], **quiet)]
        for i in range(workers):
            self.procs.append(subprocess.Popen(
                [DASK, "worker", self.address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                 "--host", "127.0.0.1", "--local-directory", str(tmp / f"w{i}")], **quiet))
        self.client = Client(self.address, timeout=60)
        self.client.wait_for_workers(workers, timeout=120)

    def close(self) -> None:
        self.client.close()
        for p in self.procs:
            p.kill()
            p.wait()


def cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def same(a: Dict[str, Any], b: Dict[str, Any]) -> bool:
    for k, v in a.items():
        if k in ("wall_seconds", "threads"):
            continue
        w = b[k]
        if isinstance(v, np.ndarray):
            if v.tobytes() != w.tobytes():
                return False
        elif v != w:
            return False
    return True


def cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a tenth of the thesis sweep (runs 10)")
    ap.add_argument("--out", help="write the figures as JSON")
    a = ap.parse_args()
    grid = dict(ns=obstacle.SWEEP_N, lambdas=obstacle.SWEEP_LAMBDAS, threshold_fracs=obstacle.SWEEP_THRESHOLD_FRACS,
                tasks=obstacle.SIM_TASKS, runs=10 if a.quick else obstacle.SWEEP_RUNS, seed=0)
    tasks_total = len(grid["ns"]) * len(grid["lambdas"]) * len(grid["threshold_fracs"]) * grid["tasks"] * grid["runs"]
    rows: List[Tuple[str, float, int, float]] = []  # (setting, wall s, units, tasks/s)
    figures: Dict[str, Any] = {"date": time.strftime("%Y-%m-%d"), "cpu": cpu_model(), "cores": os.cpu_count(),
                               "load_before": os.getloadavg()[0], "shoal": shoal.__version__,
                               "tasks": tasks_total, "runs": grid["runs"]}

    for threads in (1, 2):
        t0 = time.perf_counter()
        ref = dict(obstacle.sweep(**grid, threads=threads))
        wall = time.perf_counter() - t0
        rows.append((f"in process, {threads} thread(s) (one native call)", wall, 0, tasks_total / wall))
        print(f"in process, {threads} thread(s): {wall:.2f} s", file=sys.stderr)

    reports: List[sd.RunReport] = []
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        for workers in (1, 2):
            cl = Cluster(workers, tmp)
            try:
                # Warm-up (imports on the workers), not timed.
                sd.obstacle_sweep(ns=(2,), lambdas=(0.5,), threshold_fracs=(0.5,), tasks=100, runs=workers * 2,
                                  beta=obstacle.BETA, client=cl.client, unit_runs=1, progress=False)
                t0 = time.perf_counter()
                got = dict(sd.obstacle_sweep(**grid, beta=obstacle.BETA, client=cl.client, progress=False,
                                             on_report=reports.append))
                wall = time.perf_counter() - t0
                assert same(got, ref), "the distributed sweep differs from the in-process one"
                units = reports[-1].units
                rows.append((f"Dask, {workers} worker process(es) x 1 thread, default units", wall, units,
                             tasks_total / wall))
                print(f"dask {workers} workers: {wall:.2f} s, {units} units", file=sys.stderr)
                # Overhead per unit: a sweep whose units do almost nothing
                # (one run of 100 tasks at N = 2).
                n_units = 2000
                t0 = time.perf_counter()
                sd.obstacle_sweep(ns=(2,), lambdas=(0.5,), threshold_fracs=(0.5,), tasks=100, runs=n_units,
                                  beta=obstacle.BETA, client=cl.client, unit_runs=1, progress=False)
                empty = (time.perf_counter() - t0) / n_units
                t0 = time.perf_counter()
                obstacle.sweep(ns=(2,), lambdas=(0.5,), threshold_fracs=(0.5,), tasks=100, runs=n_units, threads=1)
                work = (time.perf_counter() - t0) / n_units
                figures[f"overhead_per_unit_{workers}"] = empty - work / workers
                print(f"dask {workers} workers: {empty * 1e3:.2f} ms per near-empty unit", file=sys.stderr)
            finally:
                cl.close()

    serial = rows[0][1]
    per_unit_1 = figures["overhead_per_unit_1"]
    # Unit work that keeps the overhead under 5 %: work >= overhead / 0.05.
    min_unit_s = per_unit_1 / 0.05
    rate = tasks_total / serial  # tasks per second per core, in process
    figures.update(rows=rows, min_unit_seconds=min_unit_s, tasks_per_core_second=rate)
    two = rows[3][1]
    eff2 = serial / (2 * two)
    projection = 1e12 / (rate * 100 * eff2)
    figures["projection_1e12_100_workers_s"] = projection

    print(f"Date: {figures['date']}. CPU: {figures['cpu']} ({figures['cores']} cores); load before "
          f"{figures['load_before']:.2f}; shoal {figures['shoal']}. The thesis sweep "
          f"({tasks_total:.3g} tasks, {grid['runs']} runs per point); results checked bit for bit.\n")
    print("| setting | wall s | units | tasks per wall s | speed-up vs 1 thread in process |")
    print("|---|---|---|---|---|")
    for name, wall, units, tps in rows:
        print(f"| {name} | {wall:.2f} | {units or '-'} | {tps:.3g} | {serial / wall:.2f}x |")
    print()
    print(f"Overhead per unit (a near-empty unit, minus its work): {per_unit_1 * 1e3:.2f} ms with 1 worker, "
          f"{figures['overhead_per_unit_2'] * 1e3:.2f} ms with 2. Under 5 %: units of at least "
          f"{min_unit_s * 1e3:.0f} ms of work, i.e. {min_unit_s * rate:.3g} tasks at the sweep's mean rate "
          f"({rate:.3g} tasks per core-second).")
    print(f"Projection: 10^12 tasks on 100 single-threaded workers at this per-core rate and the 2-worker "
          f"efficiency measured here ({eff2:.2f}): {projection:.0f} s ({projection / 60:.1f} min).")
    if a.out:
        Path(a.out).write_text(json.dumps(figures, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
