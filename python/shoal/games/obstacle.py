"""Personalities and leadership in obstacle removal (thesis chapter 6).

Exposed as :mod:`shoal.games.obstacle`. The model (section 6.2.1): N fish
with personalities s_i in (0, 1]; in each task the fish with the shortest
exponential decision time (mean 1/s_i) initiates, every other fish follows
with probability 1 - s_i or free-rides, the obstacle is removed with
probability f(n_C, T) = 1 / (1 + exp(-beta (n_C - T))) (eq. 6.2), and the
initiator's personality is updated by s <- r lambda + s (1 - lambda)
(eq. 6.4, r = 1 on success).

Everything runs in the Rust engine (``shoal_games::obstacle``); sweeps
release the GIL and stop on Ctrl-C. Results are numpy arrays and dicts.

Seeds: run ``r`` of a point uses the stream seeded from ``(seed, point, r)``,
so :func:`evolve` with ``run=r`` reproduces run ``r`` of :func:`run` (and of
``shoal games obstacle``) exactly.
"""

from __future__ import annotations

import math

from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple, TypedDict, cast

import numpy as np
import numpy.typing as npt

from .. import _shoal
from ..errors import ParameterError

if TYPE_CHECKING:
    from .._shoal import ChangedTaskCase, FixedTaskCase, ObstacleFit, ObstacleRunRecord, ObstacleTrace

__all__ = [
    "BETA",
    "SWEEP_N",
    "SWEEP_LAMBDAS",
    "SWEEP_THRESHOLD_FRACS",
    "SWEEP_RUNS",
    "SIM_TASKS",
    "EXPERIMENT_TASKS",
    "TABLE_6_2",
    "TABLE_6_3",
    "success_probability",
    "schedule",
    "changed_schedule",
    "evolve",
    "run",
    "sweep",
    "fixed_tasks",
    "changed_tasks",
    "experimental_setting",
    "table_6_1",
    "parse_table",
    "fit",
    "fit_table",
    "goodness_vs_beta",
    "min_acceptable_beta",
]

# The presets are the Rust engine's (``shoal_games::obstacle::experiments``).
#: The steepness of eq. (6.2) chosen in section 6.3.2.
BETA: float = _shoal.OBSTACLE_BETA
#: Largest group N (shoal_games::limits::MAX_FISH).
MAX_FISH: int = _shoal.OBSTACLE_MAX_FISH
#: Group sizes of the statistical sweep (section 6.4.2).
SWEEP_N: Tuple[int, ...] = tuple(_shoal.OBSTACLE_SWEEP_N)
#: Update rates of the sweep (0.1 .. 0.9).
SWEEP_LAMBDAS: Tuple[float, ...] = tuple(_shoal.OBSTACLE_SWEEP_LAMBDAS)
#: T / N of the sweep (0.1 .. 1.0).
SWEEP_THRESHOLD_FRACS: Tuple[float, ...] = tuple(_shoal.OBSTACLE_SWEEP_THRESHOLD_FRACS)
#: Runs per point of the statistical sweep.
SWEEP_RUNS: int = _shoal.OBSTACLE_SWEEP_RUNS
#: Tasks per evolution in the simulations (section 6.2.2).
SIM_TASKS: int = _shoal.OBSTACLE_SIM_TASKS
#: Tasks per evolution in the robot experiments (section 6.2.2).
EXPERIMENT_TASKS: int = _shoal.OBSTACLE_EXPERIMENT_TASKS
#: Table 6.2 as printed: (T, SSE, R-square, RMSE) of obstacles 1-3 at beta = 10.
TABLE_6_2: Tuple[Tuple[float, float, float, float], ...] = tuple(_shoal.OBSTACLE_TABLE_6_2)
#: Table 6.3 (robot experiments): (N, obstacle, mean n_C, mean n_B, success rate).
TABLE_6_3: Tuple[Tuple[int, int, float, float, float], ...] = tuple(_shoal.OBSTACLE_TABLE_6_3)

Schedule = List[Tuple[int, float]]


def success_probability(n_c: Any, threshold: float, beta: float = BETA) -> npt.NDArray[np.float64]:
    """f(n_C, T) of eq. (6.2), elementwise over ``n_c`` (computed in Rust)."""
    arr = np.asarray(n_c, dtype=np.float64)
    out = np.array([_shoal.obstacle_success_probability(float(x), threshold, beta) for x in arr.ravel()])
    return out.reshape(arr.shape)


def schedule(
    n: int,
    threshold: Optional[float] = None,
    threshold_frac: Optional[float] = None,
    segments: Optional[Sequence[Tuple[int, float]]] = None,
) -> Schedule:
    """A threshold schedule ``[(first_task, T), ...]`` (first task 1).

    Give one of ``threshold`` (fixed T), ``threshold_frac`` (T = f N) or
    ``segments``; the default is T = 0.4 N.
    """
    from ..errors import ParameterError

    given = sum(x is not None for x in (threshold, threshold_frac, segments))
    if given > 1:
        raise ParameterError("give only one of threshold, threshold_frac, segments")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_FISH:
        raise ParameterError(
            "fish (N) = %r is not an integer in [1, %d] (shoal_games::limits::MAX_FISH)"
            % (n, MAX_FISH)
        )

    def finite(name: str, value: float) -> float:
        v = float(value)
        if not math.isfinite(v) or v < 0.0:
            raise ParameterError("%s = %r: must be finite and >= 0" % (name, value))
        return v

    if segments is not None:
        return [(int(k), finite("segments threshold", t)) for k, t in segments]
    if threshold is not None:
        return [(1, finite("threshold", threshold))]
    if threshold_frac is not None:
        return [(1, finite("threshold_frac", threshold_frac) * n)]
    return [(1, 0.4 * n)]


def changed_schedule(n: int = 10) -> Schedule:
    """Section 6.4.3 (errata 3): T = 0.1N for tasks 1-2000, 0.9N for 2001-4000, 0.1N after."""
    return _shoal.obstacle_changed_schedule(n)


def evolve(
    n: int = 10,
    lam: float = 0.9,
    threshold: Optional[float] = None,
    *,
    threshold_frac: Optional[float] = None,
    segments: Optional[Sequence[Tuple[int, float]]] = None,
    tasks: int = SIM_TASKS,
    seed: int = 0,
    run: int = 0,
    beta: float = BETA,
    initial: Optional[Sequence[float]] = None,
    literal: bool = False,
) -> ObstacleTrace:
    """One evolution with full per-task records (Figs. 6.13-6.18, 6.35-6.37).

    Returns a dict of numpy arrays: ``personalities`` (tasks x N, after each
    task's update), ``initiator`` (0-based), ``n_c``, ``n_b``, ``success``,
    ``threshold``, ``roles`` (tasks x N: 0 initiator, 1 follower, 2
    free-rider), ``role_counts`` and ``role_percent`` (N x 3).
    ``literal=True`` uses the literal reading of the thesis (N exponential
    decision times) instead of the fast sampler: same law, other stream use.
    The record holds at most 2^26 values: tasks x N <= 67 108 864 (and
    N <= 4095, tasks <= 10^9), checked before anything is allocated.
    """
    sched = schedule(n, threshold, threshold_frac, segments)
    init = None if initial is None else [float(s) for s in initial]
    return _shoal.obstacle_evolve(
        n, lam, sched, tasks, seed=seed, run=run, beta=beta, initial=init, literal=literal
    )


def run(
    n: int = 10,
    lam: float = 0.9,
    threshold: Optional[float] = None,
    *,
    threshold_frac: Optional[float] = None,
    segments: Optional[Sequence[Tuple[int, float]]] = None,
    tasks: int = SIM_TASKS,
    runs: int = SWEEP_RUNS,
    seed: int = 0,
    beta: float = BETA,
    initial: Optional[Sequence[float]] = None,
    threads: Optional[int] = None,
) -> ObstacleRunRecord:
    """Means over ``runs`` evolutions of one point: ``n_c``, ``n_b``,
    ``n_c_frac``, ``n_b_frac``, ``mean_s``, ``success_rate`` and their 95 %
    confidence half-widths over runs in ``ci95``.

    Limits (``shoal_games::limits``, checked before any work; a
    ``ParameterError`` names the parameter and the limit): N <= 4095,
    ``tasks`` <= 10^9, ``runs`` <= 2^24, ``threads`` in 1..1024 (None: all
    cores), tasks x runs <= 10^12."""
    sched = schedule(n, threshold, threshold_frac, segments)
    init = None if initial is None else [float(s) for s in initial]
    return _shoal.obstacle_run(
        n, lam, sched, tasks, runs, seed=seed, beta=beta, initial=init, threads=threads
    )


_F64 = npt.NDArray[np.float64]

#: What :func:`sweep` returns: the native sweep's record
#: (``_shoal.obstacle_sweep``) with every per-point array reshaped to
#: ``(len(ns), len(lambdas), len(threshold_fracs))``, plus the axes.
SweepResult = TypedDict(
    "SweepResult",
    {
        "n": npt.NDArray[np.uint64],
        "lambda": _F64,
        "threshold": _F64,
        "threshold_frac": _F64,
        "n_c": _F64,
        "n_c_ci95": _F64,
        "n_b": _F64,
        "n_b_ci95": _F64,
        "n_c_frac": _F64,
        "n_c_frac_ci95": _F64,
        "n_b_frac": _F64,
        "n_b_frac_ci95": _F64,
        "mean_s": _F64,
        "mean_s_ci95": _F64,
        "success_rate": _F64,
        "success_rate_ci95": _F64,
        "tasks": int,
        "runs": int,
        "seed": int,
        "beta": float,
        "total_tasks": int,
        "wall_seconds": float,
        "threads": int,
        "ns": npt.NDArray[np.int64],
        "lambdas": _F64,
        "threshold_fracs": _F64,
    },
)


class ThesisValues(TypedDict):
    """The thesis's measured values of one Table 6.3 point."""

    n_c: float
    n_b: float
    success_rate: float


class _Quantities(TypedDict):
    n_c: float
    n_b: float
    n_c_frac: float
    n_b_frac: float
    mean_s: float
    success_rate: float


#: One entry of :func:`experimental_setting`: the model's run record
#: (:func:`run`) with the obstacle and the thesis's measured values.
ExperimentalPoint = TypedDict(
    "ExperimentalPoint",
    {
        "n_c": float,
        "n_b": float,
        "n_c_frac": float,
        "n_b_frac": float,
        "mean_s": float,
        "success_rate": float,
        "ci95": _Quantities,
        "n": int,
        "lambda": float,
        "threshold": float,
        "threshold_frac": float,
        "beta": float,
        "tasks": int,
        "runs": int,
        "seed": int,
        "wall_seconds": float,
        "obstacle": int,
        "thesis": ThesisValues,
    },
)


def sweep(
    ns: Sequence[int] = SWEEP_N,
    lambdas: Sequence[float] = SWEEP_LAMBDAS,
    threshold_fracs: Sequence[float] = SWEEP_THRESHOLD_FRACS,
    *,
    tasks: int = SIM_TASKS,
    runs: int = SWEEP_RUNS,
    seed: int = 0,
    beta: float = BETA,
    threads: Optional[int] = None,
    client: Optional[Any] = None,
    store: Optional[str] = None,
    unit_runs: Optional[int] = None,
    progress: bool = True,
) -> SweepResult:
    """The statistical sweep of section 6.4.2 over N x lambda x T/N.

    Every quantity (``n_c``, ``n_b``, ``n_c_frac``, ``n_b_frac``,
    ``mean_s``, ``success_rate`` and ``<name>_ci95``) is an array of shape
    ``(len(ns), len(lambdas), len(threshold_fracs))``; ``wall_seconds`` and
    ``total_tasks`` describe the run. The defaults are the thesis's sweep
    (1.08e9 tasks). Limits as :func:`run`, plus at most 2^20 points and
    points x runs <= 2^24.

    With ``client`` (a ``dask.distributed.Client``) or ``store`` (a
    directory), the sweep runs in units of (point, ``unit_runs`` runs) on
    the cluster (or on ``threads`` threads here), stored and resumable
    (:func:`shoal.distributed.obstacle_sweep`, same bits); ``progress``
    shows its bar. Without either, one native call, as ever.
    """
    if client is not None or store is not None:
        from ..distributed import obstacle_sweep

        return obstacle_sweep(
            ns,
            lambdas,
            threshold_fracs,
            tasks=tasks,
            runs=runs,
            seed=seed,
            beta=beta,
            client=client,
            store=store,
            unit_runs=unit_runs,
            threads=threads,
            progress=progress,
        )
    if unit_runs is not None:
        raise ParameterError("unit_runs needs a client or a store (it sizes the units of a distributed sweep)")
    raw = _shoal.obstacle_sweep(
        [int(n) for n in ns],
        [float(x) for x in lambdas],
        [float(x) for x in threshold_fracs],
        tasks,
        runs,
        seed=seed,
        beta=beta,
        threads=threads,
    )
    return _shape_sweep(raw, ns, lambdas, threshold_fracs)


def _shape_sweep(
    raw: Any, ns: Sequence[int], lambdas: Sequence[float], threshold_fracs: Sequence[float]
) -> SweepResult:
    """The native sweep dict with its arrays in the grid's shape."""
    shape = (len(ns), len(lambdas), len(threshold_fracs))
    out = {k: v.reshape(shape) if isinstance(v, np.ndarray) else v for k, v in raw.items()}
    out["ns"] = np.asarray(ns)
    out["lambdas"] = np.asarray(lambdas, dtype=np.float64)
    out["threshold_fracs"] = np.asarray(threshold_fracs, dtype=np.float64)
    return cast(SweepResult, out)


def fixed_tasks() -> List[FixedTaskCase]:
    """Settings of Figs. 6.13-6.18: N = 10, T/N in {0.1, 0.4, 0.9}, lambda in {0.4, 0.9}."""
    return _shoal.obstacle_fixed_tasks()


def changed_tasks() -> List[ChangedTaskCase]:
    """Settings of Figs. 6.35-6.37: N = 10, the changed schedule, lambda in {0.1, 0.4, 0.9}."""
    return _shoal.obstacle_changed_tasks()


def table_6_1() -> List[Tuple[str, List[float], List[float]]]:
    """Table 6.1: ``(label, n_c, success rates)`` of obstacles 1-3."""
    rows: List[Tuple[str, List[float], List[float]]] = _shoal.obstacle_table_6_1()
    return rows


def parse_table(text: str) -> List[Tuple[str, List[float], List[float]]]:
    """Parses a table laid out as Table 6.1 (``label,n_C...`` header, rates as fractions or ``57%``)."""
    rows: List[Tuple[str, List[float], List[float]]] = _shoal.obstacle_parse_table(text)
    return rows


def fit(n_c: Sequence[float], rates: Sequence[float], beta: float = BETA, label: str = "") -> ObstacleFit:
    """Least-squares T of eq. (6.2) at fixed beta: ``T``, ``sse``, ``r2``, ``rmse`` (section 6.3.2)."""
    return _shoal.obstacle_fit([float(x) for x in n_c], [float(r) for r in rates], beta, label)


def fit_table(
    tables: Optional[List[Tuple[str, List[float], List[float]]]] = None, beta: float = BETA
) -> List[ObstacleFit]:
    """Table 6.2: the fit of every obstacle (default Table 6.1)."""
    rows = table_6_1() if tables is None else tables
    return [fit(n, r, beta, label) for label, n, r in rows]


def experimental_setting(runs: int = 1000, seed: int = 0, beta: float = BETA) -> List[ExperimentalPoint]:
    """The model's counterpart of Table 6.3: N = 2..5, lambda = 0.9, 100
    tasks, T from the fit of Table 6.1; each entry holds the model's means
    (over ``runs``) and the thesis's measured values."""
    ts = [f["T"] for f in fit_table(beta=beta)]
    out: List[ExperimentalPoint] = []
    for point, (n, ob, nc, nb, sr) in enumerate(TABLE_6_3):
        r = run(n, 0.9, ts[ob - 1], tasks=EXPERIMENT_TASKS, runs=runs, seed=seed + point, beta=beta)
        thesis: ThesisValues = {"n_c": nc, "n_b": nb, "success_rate": sr}
        out.append(cast(ExperimentalPoint, {**r, "obstacle": ob, "thesis": thesis}))
    return out


def goodness_vs_beta(
    betas: Sequence[float], tables: Optional[List[Tuple[str, List[float], List[float]]]] = None
) -> Dict[str, npt.NDArray[np.float64]]:
    """Goodness of fit as a function of beta: arrays ``T``, ``sse``, ``rmse``, ``r2`` of shape (len(betas), obstacles)."""
    rows = table_6_1() if tables is None else tables
    fits = [fit_table(rows, b) for b in betas]
    return {
        "beta": np.asarray(betas, dtype=np.float64),
        **{k: np.array([[f[k] for f in fb] for fb in fits]) for k in ("T", "sse", "rmse", "r2")},
    }


def min_acceptable_beta(
    rmse_max: float = 1e-3,
    lo: float = 1.0,
    hi: float = 50.0,
    tables: Optional[List[Tuple[str, List[float], List[float]]]] = None,
) -> Optional[float]:
    """Smallest beta in [lo, hi] from which the worst RMSE stays below ``rmse_max`` (thesis: about 9)."""
    rows = table_6_1() if tables is None else tables
    b: Optional[float] = _shoal.obstacle_min_acceptable_beta(rows, rmse_max, lo, hi)
    return b
