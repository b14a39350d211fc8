"""Real-fish agents (thesis section 7.2, issue 19; docs/fish-agents.md).

The zone model of Couzin et al. 2002 and its leadership variant of Couzin
et al. 2005 (crate ``shoal-sim2d``, module ``agents``), as the CLI's
``shoal sim states | informed | leadership``: every function takes the
same options, runs the same Rust code (seeded, parallel on ``threads``
threads, the same bits for any count, GIL released, Ctrl-C raises
KeyboardInterrupt) and returns numpy arrays of what ``--json`` prints.
The mixed shoal in the tank (robots among agents, ``kind = "shoal"``) is a
scenario for :func:`shoal.sim.run` (``shoal.sim.experiment_scenario("mixed_shoal")``).

>>> from shoal import agents
>>> r = agents.states(n=20, delta_ro=[0.0, 2.0, 13.0], settle=200, measure=100)  # doctest: +SKIP
>>> r.p, r.m, r.state  # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, List, Optional, Sequence

import numpy as np

from . import _shoal
from .errors import ParameterError
from .sim import ProgressArg, _count, _f, _floats, _progress

if TYPE_CHECKING:
    from ._shoal import JsonObject

__all__ = [
    "Hysteresis",
    "InformedResult",
    "LeadershipResult",
    "StatesResult",
    "hysteresis",
    "informed",
    "leadership",
    "states",
]


@dataclass
class StatesResult:
    """Order parameters against delta r_o (Couzin 2002, Fig. 2-3), one
    entry per point: ``delta_ro``, the polarisation ``p`` and the angular
    momentum ``m`` (means over the runs), their standard deviations ``p_sd``
    and ``m_sd``, and the collective ``state`` ("Swarm", "Torus",
    "DynamicParallel", "HighlyParallel"; an array of str). ``settings`` the
    sweep's settings (N, the zones, steps, runs, seed)."""

    settings: "JsonObject"
    delta_ro: np.ndarray
    p: np.ndarray
    m: np.ndarray
    p_sd: np.ndarray
    m_sd: np.ndarray
    state: np.ndarray


@dataclass
class Hysteresis:
    """Couzin 2002's hysteresis (Fig. 4): ``increasing`` (delta r_o raised
    from a swarm) and ``decreasing`` (lowered from a parallel group) branches
    over the same ``delta_ro``, and the areas between their ``m`` and ``p``
    curves (trapezoidal over delta r_o)."""

    settings: "JsonObject"
    increasing: StatesResult
    decreasing: StatesResult
    m_area: float
    p_area: float


def _states(settings: "JsonObject", points: List[Any]) -> StatesResult:
    def col(k: str) -> np.ndarray:
        return np.array([_f(p[k]) for p in points], dtype=float)

    return StatesResult(settings=settings, delta_ro=col("delta_ro"), p=col("p"), m=col("m"),
                        p_sd=col("p_sd"), m_sd=col("m_sd"),
                        state=np.array([str(p["state"]) for p in points], dtype=str))


def _space(space: str) -> str:
    if space not in ("3d", "2d"):
        raise ParameterError(f"space {space!r}: expected \"3d\" or \"2d\"")
    return space


def states(
    *,
    space: str = "3d",
    n: Optional[int] = None,
    delta_ro: Optional[Sequence[float]] = None,
    delta_ra: Optional[float] = None,
    settle: Optional[int] = None,
    measure: Optional[int] = None,
    runs: Optional[int] = None,
    seed: int = 1,
    threads: Optional[int] = None,
    progress: ProgressArg = False,
) -> StatesResult:
    """``shoal sim states``: Couzin et al. 2002's collective states as delta
    r_o grows, every run from a fresh random start. Defaults (the paper's):
    ``space`` "3d" ("2d": the tank's plane), N = 100, delta r_o = 0, 1, ...,
    15, delta r_a = 14, 3000 settling and 1000 measured steps per point, 1
    run per point, seed 1. Invalid values raise
    :class:`~shoal.errors.ParameterError` with the simulator's message.
    ``progress``: True for a tqdm bar, or a callable receiving the fraction
    done."""
    d = _call(_shoal.agents_states, progress, "states", space=_space(space), n=_count("n", n),
              delta_ro=_floats("delta_ro", delta_ro), delta_ra=delta_ra,
              settle=_count("settle", settle), measure=_count("measure", measure),
              hysteresis=False, runs=_count("runs", runs), seed=_count("seed", seed),
              threads=_count("threads", threads))
    return _states(d["settings"], d["points"])


def hysteresis(
    *,
    space: str = "3d",
    n: Optional[int] = None,
    delta_ro: Optional[Sequence[float]] = None,
    delta_ra: Optional[float] = None,
    settle: Optional[int] = None,
    measure: Optional[int] = None,
    runs: Optional[int] = None,
    seed: int = 1,
    threads: Optional[int] = None,
    progress: ProgressArg = False,
) -> Hysteresis:
    """``shoal sim states --hysteresis``: delta r_o increased from a swarm
    and decreased from a parallel group, the state carried over between
    points (Couzin 2002, Fig. 4); settings and defaults as :func:`states`."""
    d = _call(_shoal.agents_states, progress, "hysteresis", space=_space(space), n=_count("n", n),
              delta_ro=_floats("delta_ro", delta_ro), delta_ra=delta_ra,
              settle=_count("settle", settle), measure=_count("measure", measure),
              hysteresis=True, runs=_count("runs", runs), seed=_count("seed", seed),
              threads=_count("threads", threads))
    h = d["hysteresis"]
    return Hysteresis(settings=d["settings"], increasing=_states(d["settings"], h["increasing"]),
                      decreasing=_states(d["settings"], h["decreasing"]),
                      m_area=_f(h["m_area"]), p_area=_f(h["p_area"]))


@dataclass
class InformedResult:
    """Couzin 2005's effective leadership, one entry per (group size,
    fraction) cell, sizes outermost: ``n``, ``fraction`` informed,
    ``informed`` (the number of informed agents), ``accuracy`` (mean over the
    runs whose group stayed whole; NaN if none did), ``accuracy_all`` (over
    every run) and ``fragmented`` (the fraction of runs that split).
    ``settings`` the sweep's settings."""

    settings: "JsonObject"
    n: np.ndarray
    fraction: np.ndarray
    informed: np.ndarray
    accuracy: np.ndarray
    accuracy_all: np.ndarray
    fragmented: np.ndarray

    def grid(self, key: str = "accuracy_all") -> np.ndarray:
        """Field ``key`` as a (sizes, fractions) array."""
        sizes = np.unique(self.n)
        return np.asarray(getattr(self, key), dtype=float).reshape(sizes.size, -1)


def informed(
    *,
    sizes: Optional[Sequence[int]] = None,
    fractions: Optional[Sequence[float]] = None,
    omega: Optional[float] = None,
    steps: Optional[int] = None,
    runs: Optional[int] = None,
    seed: int = 1,
    threads: Optional[int] = None,
    progress: ProgressArg = False,
) -> InformedResult:
    """``shoal sim informed``: Couzin et al. 2005's effective leadership
    with informed agents in free 2-D space. Defaults: sizes 10, 50, 100,
    200; fractions 0, 0.025, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5; omega 0.5; 1500
    steps (the direction measured over the last third); 20 runs per cell;
    seed 1. Errors and progress as :func:`states`."""
    d = _call(_shoal.agents_informed, progress, "informed",
              sizes=None if sizes is None else [_count("sizes", s) for s in sizes],
              fractions=_floats("fractions", fractions), omega=omega,
              steps=_count("steps", steps), runs=_count("runs", runs), seed=_count("seed", seed),
              threads=_count("threads", threads))
    pts = d["points"]
    return InformedResult(
        settings=d["settings"],
        n=np.array([p["n"] for p in pts], dtype=np.int64),
        fraction=np.array([_f(p["fraction"]) for p in pts]),
        informed=np.array([p["informed"] for p in pts], dtype=np.int64),
        accuracy=np.array([_f(p["accuracy"]) for p in pts]),
        accuracy_all=np.array([_f(p["accuracy_all"]) for p in pts]),
        fragmented=np.array([_f(p["fragmented"]) for p in pts]),
    )


@dataclass
class LeadershipResult:
    """Robots leading fish agents across the tank, one entry per number of
    robots: ``robots``, ``robot_fraction`` (robots / (fish + robots)),
    ``accuracy`` (the shoal's displacement toward the robots' target, cosine,
    mean over the runs) and ``arrived`` (the fraction of agents within the
    arrival radius at the end); ``fish``, ``duration_s``, ``runs``,
    ``seed``."""

    fish: int
    duration_s: float
    runs: int
    seed: int
    robots: np.ndarray
    robot_fraction: np.ndarray
    accuracy: np.ndarray
    arrived: np.ndarray


def leadership(
    *,
    fish: Optional[int] = None,
    robots: Optional[Sequence[int]] = None,
    acceptance: Optional[float] = None,
    duration: Optional[float] = None,
    runs: Optional[int] = None,
    seed: int = 1,
    threads: Optional[int] = None,
    progress: ProgressArg = False,
) -> LeadershipResult:
    """``shoal sim leadership``: robots running shoal-control's go-to
    controller lead fish agents across the 3 m x 2 m tank (Couzin 2005 with
    robots as the informed individuals). Defaults: 20 fish, robots 0, 1, 2,
    4 (each 0..=14), acceptance 1 (the fish take a robot for a conspecific),
    30 s per run, 3 runs per point, seed 1. Errors and progress as
    :func:`states`."""
    d = _call(_shoal.agents_leadership, progress, "leadership", fish=_count("fish", fish),
              robots=None if robots is None else [_count("robots", r) for r in robots],
              acceptance=acceptance, duration=duration, runs=_count("runs", runs),
              seed=_count("seed", seed), threads=_count("threads", threads))
    pts = d["points"]
    return LeadershipResult(
        fish=int(d["fish"]), duration_s=float(d["duration_s"]), runs=int(d["runs"]),
        seed=int(d["seed"]),
        robots=np.array([p["robots"] for p in pts], dtype=np.int64),
        robot_fraction=np.array([_f(p["robot_fraction"]) for p in pts]),
        accuracy=np.array([_f(p["accuracy"]) for p in pts]),
        arrived=np.array([_f(p["arrived"]) for p in pts]),
    )


def _call(fn: Any, progress: ProgressArg, what: str, **kw: Any) -> Any:
    cb, close = _progress(progress, what)
    try:
        return fn(progress=cb, **kw)
    finally:
        close()
