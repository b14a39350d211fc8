"""The unit functions that workers run: plain module-level functions
(pickled by reference, so a worker needs shoal installed, not the caller's
code) that call one native unit (GIL released) and return its result as a
``pyarrow.Table`` of per-run records.
"""

from __future__ import annotations

import json
from typing import Any, List, Optional, Sequence, Tuple

from .. import _shoal

__all__ = [
    "obstacle_unit",
    "fermi_unit",
    "monte_carlo_unit",
    "sim_unit",
    "tune_unit",
]


def obstacle_unit(
    ns: Sequence[int],
    lambdas: Sequence[float],
    threshold_fracs: Sequence[float],
    tasks: int,
    runs: int,
    segments: Sequence[Tuple[int, int, int]],
    seed: int,
    beta: float,
) -> Any:
    """Runs the (point, first run, end run) segments of the chapter 6
    sweep, one after the other; one row per run, in segment order."""
    import pyarrow as pa

    cols: dict = {k: [] for k in ("point", "run", "tasks", "n_c", "n_b", "success_rate", "mean_s")}
    for point, start, end in segments:
        d = _shoal.obstacle_sweep_unit(
            list(ns), list(lambdas), list(threshold_fracs), tasks, runs, point, start, end, seed=seed, beta=beta
        )
        cols["point"].extend([point] * (end - start))
        cols["run"].extend(range(start, end))
        for k in ("tasks", "n_c", "n_b", "success_rate", "mean_s"):
            cols[k].extend(d[k].tolist())
    types = {"point": pa.uint32(), "run": pa.uint64(), "tasks": pa.uint64()}
    return pa.table({k: pa.array(v, type=types.get(k, pa.float64())) for k, v in cols.items()})


def fermi_unit(
    strategies: str,
    etas: Sequence[float],
    point: int,
    runs: int,
    start: int,
    end: int,
    settings: Any,
) -> Any:
    """Runs ``start..end`` of one eta of the Fermi sweep (section 5.3)."""
    import pyarrow as pa

    d = _shoal.games_fermi_unit(strategies, list(etas), point, runs, start, end, **settings)
    counts = d["counts"]
    cols = {
        "run": pa.array(range(start, end), type=pa.uint64()),
        "k": pa.array(d["k"], type=pa.float64()),
        "games": pa.array(d["games"], type=pa.uint64()),
        "absorbed": pa.array(d["absorbed"], type=pa.bool_()),
    }
    for s in range(counts.shape[1]):
        cols[f"count_{s}"] = pa.array(counts[:, s], type=pa.uint32())
    return pa.table(cols)


def monte_carlo_unit(
    neighbors: List[List[int]],
    runs: int,
    start: int,
    end: int,
    seed: Optional[int],
    t_end: Optional[float],
    dt: Optional[float],
    tol: Optional[float],
    omega: Optional[float],
    gamma: Optional[float],
) -> Any:
    """Runs ``start..end`` of the formation Monte Carlo (Theorem 4.2.5) on
    the graph of the given (1-based) neighbour lists."""
    import pyarrow as pa

    g = _shoal.PhaseGraph.from_neighbor_lists(neighbors, one_based=True)
    errs, sync = _shoal.formation_monte_carlo_unit(
        g, runs, start, end, seed=seed, t_end=t_end, dt=dt, tol=tol, omega=omega, gamma=gamma
    )
    return pa.table(
        {
            "run": pa.array(range(start, end), type=pa.uint64()),
            "final_error": pa.array(errs, type=pa.float64()),
            "sync_time": pa.array(sync, type=pa.float64()),
        }
    )


def sim_unit(scenario: str, file: str, index: int, seed: int) -> Any:
    """Runs one scenario with one seed; its summary as JSON text."""
    import pyarrow as pa

    d = _shoal.sim_run(scenario, file, None, None, seed)
    return pa.table(
        {
            "scenario": pa.array([index], type=pa.uint32()),
            "seed": pa.array([seed], type=pa.uint64()),
            "summary": pa.array([json.dumps(d["summary"], sort_keys=True)], type=pa.string()),
        }
    )


def tune_unit(evaluation: Any, freq: float, positions: List[List[float]]) -> Any:
    """The simulated speed of each gait at ``freq`` (the fitness of the
    APSO of section 3.2), with the gait it measured."""
    import pyarrow as pa

    speeds = _shoal.sim_gait_speeds(freq, positions, evaluation["duration"], evaluation["settle"], evaluation["dt"])
    return pa.table(
        {
            "position": pa.array(positions, type=pa.list_(pa.float64())),
            "speed": pa.array(speeds, type=pa.float64()),
        }
    )
