"""The sweeps of shoal split into units: the chapter 6 sweep, the Fermi
sweep, the formation Monte Carlo and batches of simulations.

Each function returns exactly what its in-process counterpart returns
(:func:`shoal.games.obstacle.sweep`, :func:`shoal.games.ch5.fermi_sweep`,
:func:`shoal.formation.monte_carlo`, ``[shoal.sim.run(s, seed=k).summary]``),
bit for bit: every unit is seeded by its coordinates as the native engines
seed their (point, run) streams, and the per-run records are reduced by the
native reduction in run order. Only the timings (``wall_seconds``,
``threads``) differ.
"""

from __future__ import annotations

import json
import os
import time
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .. import _shoal
from ..errors import ParameterError
from . import units as U
from .engine import RunReport, Unit, run_units

if TYPE_CHECKING:
    from .._shoal import JsonObject, MonteCarloResult
    from ..games.ch5 import FermiResult
    from ..games.obstacle import SweepResult

__all__ = [
    "FERMI_UNIT_RUNS",
    "MONTE_CARLO_UNIT_RUNS",
    "OBSTACLE_UNIT_WORK",
    "obstacle_sweep",
    "fermi_sweep",
    "monte_carlo",
    "sim_batch",
]

#: Default size of a chapter 6 unit, in tasks x (N + 8) (a task's cost
#: grows as about 150 + 18 N instructions): ~80 ms of one core, so that
#: Dask's ~2-3 ms per unit stays under 5 % (docs/performance.md,
#: "shoal.distributed"). Small points are packed together into one unit,
#: large ones split into blocks of runs.
OBSTACLE_UNIT_WORK = 100_000_000

Report = Optional[Callable[[RunReport], None]]
#: A store directory.
PathLike = Union[str, "os.PathLike[str]"]


def _blocks(runs: int, size: int) -> List[Tuple[int, int]]:
    return [(s, min(runs, s + size)) for s in range(0, runs, size)]


def _check_size(name: str, v: Optional[int]) -> Optional[int]:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise ParameterError(f"{name} must be an integer >= 1, not {v!r}")
    return int(v)


def _version() -> str:
    return str(_shoal.__version__)


def obstacle_sweep(
    ns: Sequence[int],
    lambdas: Sequence[float],
    threshold_fracs: Sequence[float],
    *,
    tasks: int,
    runs: int,
    seed: int = 0,
    beta: float,
    client: Optional[Any] = None,
    store: Optional[PathLike] = None,
    unit_runs: Optional[int] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    on_report: Report = None,
) -> "SweepResult":
    """:func:`shoal.games.obstacle.sweep` in units of (point, block of runs).

    ``unit_runs`` runs per unit (default: about :data:`OBSTACLE_UNIT_WORK`
    fish-tasks per unit). The grid, sizes and limits are checked by the
    native engine before any unit is submitted."""
    from ..games.obstacle import _shape_sweep

    ns_l, lam_l, fr_l = [int(n) for n in ns], [float(x) for x in lambdas], [float(x) for x in threshold_fracs]
    unit_runs = _check_size("unit_runs", unit_runs)
    # The grid and the limits (points, points x runs, total tasks), checked
    # by the native engine before any unit is made.
    _shoal.obstacle_sweep_check(ns_l, lam_l, fr_l, tasks, runs, beta=beta)
    units: List[Unit] = []
    points = [n for n in ns_l for _lam in lam_l for _fr in fr_l]
    for segments in _pack(points, tasks, runs, unit_runs):
        (p0, s0, _), (p1, _, e1) = segments[0], segments[-1]
        name = f"p{p0:06d}r{s0:09d}-p{p1:06d}r{e1:09d}"
        units.append(Unit(name, U.obstacle_unit, (ns_l, lam_l, fr_l, tasks, runs, segments, seed, beta)))
    order = [u.name for u in units]
    description = {
        "version": _version(),
        "ns": ns_l,
        "lambdas": lam_l,
        "threshold_fracs": fr_l,
        "tasks": tasks,
        "runs": runs,
        "seed": seed,
        "beta": beta,
        "unit_runs": unit_runs,
        "unit_work": None if unit_runs else OBSTACLE_UNIT_WORK,
    }
    t0 = time.perf_counter()
    reports: List[RunReport] = []
    tables = run_units(
        "obstacle-sweep",
        description,
        units,
        client=client,
        store=store,
        threads=threads,
        progress=progress,
        on_report=_collect(reports, on_report),
    )
    cols = _concat(tables, order, ["n_c", "n_b", "success_rate", "mean_s"])
    raw = _shoal.obstacle_sweep_reduce(
        ns_l,
        lam_l,
        fr_l,
        tasks,
        runs,
        cols,
        seed=seed,
        beta=beta,
        wall_seconds=time.perf_counter() - t0,
        threads=reports[0].threads,
    )
    return _shape_sweep(raw, ns_l, lam_l, fr_l)


def _pack(points: List[int], tasks: int, runs: int, unit_runs: Optional[int]) -> List[List[Tuple[int, int, int]]]:
    """The units of a chapter 6 sweep as lists of (point, first run, end
    run), in (point, run) order: ``unit_runs`` runs of one point each when
    given, else consecutive points and blocks of runs packed to about
    :data:`OBSTACLE_UNIT_WORK` each."""
    if unit_runs is not None:
        return [[(p, s, e)] for p in range(len(points)) for s, e in _blocks(runs, unit_runs)]
    out: List[List[Tuple[int, int, int]]] = []
    current: List[Tuple[int, int, int]] = []
    room = float(OBSTACLE_UNIT_WORK)
    for p, n in enumerate(points):
        per_run = float(tasks) * (n + 8)
        start = 0
        while start < runs:
            # At least one run, even where it overshoots the room left.
            take = max(1, min(runs - start, int(room // per_run)))
            current.append((p, start, start + take))
            start += take
            room -= take * per_run
            if room < per_run:
                out.append(current)
                current, room = [], float(OBSTACLE_UNIT_WORK)
    if current:
        out.append(current)
    return out


def _collect(reports: List[RunReport], on_report: Report) -> Callable[[RunReport], None]:
    def f(r: RunReport) -> None:
        reports.append(r)
        if on_report is not None:
            on_report(r)

    return f


def _concat(tables: Dict[str, Any], order: List[str], names: Sequence[str]) -> Dict[str, List[Any]]:
    """Columns of the units' tables concatenated in ``order``."""
    out: Dict[str, List[Any]] = {n: [] for n in names}
    for u in order:
        t = tables[u]
        for n in names:
            out[n].extend(t.column(n).to_pylist())
    return out


#: Default runs per formation Monte Carlo unit.
MONTE_CARLO_UNIT_RUNS = 8


def monte_carlo(
    graph: Any,
    runs: int,
    *,
    seed: Optional[int] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    tol: Optional[float] = None,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
    client: Optional[Any] = None,
    store: Optional[PathLike] = None,
    unit_runs: Optional[int] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    on_report: Report = None,
) -> "MonteCarloResult":
    """:func:`shoal.formation.monte_carlo` in units of ``unit_runs`` runs
    (default :data:`MONTE_CARLO_UNIT_RUNS`) of the graph (a
    ``PhaseGraph``); run r starts from the stream (seed, 0, r) whatever
    unit it is in. Settings left at None keep the native defaults."""
    unit_runs = _check_size("unit_runs", unit_runs) or MONTE_CARLO_UNIT_RUNS
    runs = _check_size("runs", runs) or 0
    neighbors = graph.neighbors()
    settings = (seed, t_end, dt, tol, omega, gamma)
    # The options and the graph are checked before any unit is made.
    _shoal.formation_monte_carlo_check(graph, runs, seed=seed, t_end=t_end, dt=dt, tol=tol, omega=omega, gamma=gamma)
    units = [
        Unit(f"r{s:09d}-{e:09d}", U.monte_carlo_unit, (neighbors, runs, s, e, *settings))
        for s, e in _blocks(runs, unit_runs)
    ]
    description = {
        "version": _version(),
        "neighbors": neighbors,
        "runs": runs,
        "seed": seed,
        "t_end": t_end,
        "dt": dt,
        "tol": tol,
        "omega": omega,
        "gamma": gamma,
        "unit_runs": unit_runs,
    }
    tables = run_units(
        "formation-monte-carlo",
        description,
        units,
        client=client,
        store=store,
        threads=threads,
        progress=progress,
        on_report=on_report,
    )
    cols = _concat(tables, [u.name for u in units], ["final_error", "sync_time"])
    return _shoal.formation_monte_carlo_reduce(runs, cols["final_error"], cols["sync_time"], tol=tol)


def sim_batch(
    scenarios: Sequence[str],
    seeds: Sequence[int],
    *,
    client: Optional[Any] = None,
    store: Optional[PathLike] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    on_report: Report = None,
) -> List[List["JsonObject"]]:
    """Every scenario run with every seed (e.g. the simulated Table 6.3:
    the obstacle scenario with many seeds): ``out[i][j]`` is the summary of
    ``shoal.sim.run(scenarios[i], seed=seeds[j])``. A scenario is TOML text
    or the path of a ``.toml`` file; each is parsed here first, so a bad
    one fails before any unit runs. One unit per (scenario, seed)."""
    from ..sim import _scenario_text

    for s in scenarios:
        if not isinstance(s, str):
            raise ParameterError(f"a scenario is TOML text or a .toml path, not {type(s).__name__}")
    texts = [_scenario_text(s) for s in scenarios]
    seed_l = [int(k) for k in seeds]
    if not texts or not seed_l:
        raise ParameterError("sim_batch needs at least one scenario and one seed")
    if len(set(seed_l)) != len(seed_l):
        raise ParameterError("sim_batch: the seeds repeat")
    for text, file in texts:
        _shoal.sim_check(text, file)
    units = [
        Unit(f"s{i:04d}-k{k:020d}", U.sim_unit, (text, file, i, k))
        for i, (text, file) in enumerate(texts)
        for k in seed_l
    ]
    description = {"version": _version(), "scenarios": [t for t, _ in texts], "seeds": seed_l}
    tables = run_units(
        "sim-batch", description, units, client=client, store=store, threads=threads, progress=progress, on_report=on_report
    )
    out: List[List["JsonObject"]] = []
    for i in range(len(texts)):
        out.append([json.loads(tables[f"s{i:04d}-k{k:020d}"].column("summary")[0].as_py()) for k in seed_l])
    return out


#: Default runs per Fermi unit (a run until absorption is ~10^4 stage
#: games at eta = 1.6: ~1 ms).
FERMI_UNIT_RUNS = 500


def fermi_sweep(
    etas: Optional[Sequence[float]] = None,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    strategies: Any = None,
    b: Optional[float] = None,
    c: Optional[float] = None,
    m: Optional[int] = None,
    population: Optional[int] = None,
    beta: Optional[float] = None,
    k0: Optional[float] = None,
    k_min: Optional[float] = None,
    k_max: Optional[float] = None,
    max_games: Optional[int] = None,
    fixed_games: Optional[int] = None,
    *,
    client: Optional[Any] = None,
    store: Optional[PathLike] = None,
    unit_runs: Optional[int] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    on_report: Report = None,
) -> "FermiResult":
    """:func:`shoal.games.ch5.fermi_sweep` in units of (eta, ``unit_runs``
    runs; default :data:`FERMI_UNIT_RUNS`); the same arguments and
    defaults (10 000 runs per eta, seed 1, the thesis's strategies)."""
    from ..games import ch5

    spec = ch5._spec(ch5.THESIS_STRATEGIES if strategies is None else strategies)
    e = ch5._etas(etas)
    settings: Dict[str, Any] = dict(
        b=b,
        c=c,
        m=ch5._m(m),
        seed=ch5._opt_uint("seed", seed),
        population=ch5._opt_uint("population", population, 2),
        beta=beta,
        k0=k0,
        k_min=k_min,
        k_max=k_max,
        max_games=ch5._opt_uint("max_games", max_games),
        fixed_games=ch5._opt_uint("fixed_games", fixed_games),
    )
    n_runs = ch5._opt_uint("runs", runs, 1)
    unit_runs = _check_size("unit_runs", unit_runs) or FERMI_UNIT_RUNS
    _shoal.games_fermi_check(spec, e, runs=n_runs, **settings)
    total = n_runs if n_runs is not None else int(_shoal.GAMES_FERMI_RUNS)
    units: List[Unit] = []
    for p in range(len(e)):
        for s0, e0 in _blocks(total, unit_runs):
            units.append(Unit(f"p{p:04d}-r{s0:012d}-{e0:012d}", U.fermi_unit, (spec, e, p, total, s0, e0, settings)))
    description = {"version": _version(), "strategies": spec, "etas": e, "runs": total, "unit_runs": unit_runs,
                   **settings}
    tables = run_units(
        "fermi-sweep", description, units, client=client, store=store, threads=threads, progress=progress,
        on_report=on_report,
    )
    order = [u.name for u in units]
    first = tables[order[0]]
    n_strategies = sum(1 for name in first.column_names if name.startswith("count_"))
    cols = _concat(tables, order, ["k", "games", "absorbed"] + [f"count_{i}" for i in range(n_strategies)])
    counts = [list(row) for row in zip(*(cols[f"count_{i}"] for i in range(n_strategies)))]
    reduce_settings = {k: v for k, v in settings.items() if k != "seed"}
    d = _shoal.games_fermi_reduce(spec, e, total, counts, cols["k"], cols["games"], cols["absorbed"],
                                  **reduce_settings)
    return ch5.FermiResult(**d)
